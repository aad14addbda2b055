"""The report page in a real headless browser (Chromium): every figure decodes and shows.

Needs ``/usr/bin/chromium`` (Debian: ``apt-get install -y chromium``); skipped cleanly without it.
"""
import os
import shutil
import subprocess

import numpy as np
import pytest

import ldvkit
from ldvkit import synth
from ldvkit._html import Page

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium")
                 if p and os.path.exists(p)), None)

pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install -y chromium)")]


def chromium(tmp_path, url, *extra, timeout=120):
    profile = tmp_path / "profile"
    profile.mkdir(exist_ok=True)
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           f"--user-data-dir={profile}", "--virtual-time-budget=10000", *extra, url]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


@pytest.fixture(scope="module")
def report_page(tmp_path_factory):
    root = tmp_path_factory.mktemp("browser")
    folder = synth.make_folder("R1", root / "data", repetitions=2, particles=list(range(1, 13)), n_beads=12,
                               seed=4)
    ldvkit.build_report(folder, root / "out", progress=False)
    return root / "out" / "report.html"


def test_every_figure_decodes_in_chromium(report_page, tmp_path):
    dom = chromium(tmp_path, report_page.as_uri(), "--dump-dom")
    n_png = len(list((report_page.parent / "figures").glob("*.png")))
    assert n_png >= 6
    # the page's own script sets this once every <img> has naturalWidth > 0
    assert f'data-figures-ready="{n_png}"' in dom, dom[:400]


def test_screenshot_shows_the_figures(report_page, tmp_path):
    shot = tmp_path / "page.png"
    chromium(tmp_path, report_page.as_uri(), f"--screenshot={shot}", "--window-size=1100,2400",
             "--hide-scrollbars")
    from matplotlib.image import imread
    img = imread(shot)
    assert img.shape[0] >= 2000 and img.shape[1] >= 1000
    # figures (colour maps) fill the page: many distinct colours, not a blank or text-only page
    rgb = (img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    colours = np.unique(rgb[::7], axis=0)
    assert len(colours) > 500


def test_content_security_policy_blocks_foreign_script(tmp_path):
    page = Page("csp")
    page.h1("csp check")
    page.raw('<script>document.documentElement.setAttribute("data-injected", "yes");</script>')
    page.raw('<img src="https://example.invalid/x.png" alt="remote">')
    path = tmp_path / "csp.html"
    path.write_text(page.render(), encoding="utf-8")
    dom = chromium(tmp_path, path.as_uri(), "--dump-dom")
    assert 'data-injected="yes"' not in dom                 # a script not hashed in the CSP does not run
    assert 'data-figures-ready="error:1"' in dom       # the remote image is blocked, and reported
