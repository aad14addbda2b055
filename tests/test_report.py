"""End-to-end tests of ``ldvkit report``: synthetic folders with known truth -> report, summary, HDF5.

Tolerances (against ``truth.json`` of ``ldvkit.synth``, 1 MHz sampling, 0.3 % LDV noise):

* ``impact_time_s``: within 0.5 us (half a sample) of the true impact on the file's own axis, per shot;
* ``striker_velocity_m_s``: the manifest's value exactly (1e-9 m/s);
* AR1 leading-pulse energy (E/E0, mean over repetitions): within 0.85..1.05 while defined, and within
  5 % of the report's own simulation of the same chain;
* pulse speed: within 3 % of the simulation's.
"""
import base64
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import h5py
import numpy as np
import pytest

import ldvkit
from ldvkit import synth
from ldvkit.cli import main

CONTRACT_KEYS = {"ldvkit_version", "n_shots", "shots", "bad_shots", "ignored_files", "particles", "repetitions",
                 "stitching", "energy", "pulse_speed_m_s", "pulse_speed_profile", "wavelength_particles"}
SHOT_KEYS = {"file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s"}
EVIL = "<script>alert(1)</script>"
EVIL_IMG = "<img src=x onerror=alert(2)>"


class Tags(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.text, self.scripts = [], [], 0

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        self.scripts += tag == "script"

    def handle_data(self, data):
        self.text.append(data)


def parse(doc):
    p = Tags()
    p.feed(doc)
    p.close()
    return p


def tree_state(folder):
    """(relative path, size, mtime_ns, sha256) of everything below ``folder``."""
    out = []
    for root, dirs, files in os.walk(folder):
        for name in sorted(dirs + files):
            p = Path(root) / name
            st = p.lstat()
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
            out.append((str(p.relative_to(folder)), st.st_size, st.st_mtime_ns, digest))
    return sorted(out)


SAMPLE_DATA = Path(__file__).resolve().parents[1] / "sample_data"


@pytest.fixture(scope="module")
def ar1(tmp_path_factory):
    """An AR1 synthetic folder (all 32 beads, 3 repetitions) and its report."""
    root = tmp_path_factory.mktemp("ar1")
    folder = synth.make_folder("AR1", root / "data", repetitions=3, seed=11)
    state = tree_state(folder)
    summary = ldvkit.build_report(folder, root / "out", progress=False)
    return folder, root / "out", summary, state


def _none_to_nan(values):
    return np.array([np.nan if x is None else x for x in values], dtype=float)


def check_against_truth(folder, out, summary, *, energy_near_one):
    """The report of a synthetic folder against its truth.json and the report's own simulation."""
    truth = json.loads((folder / "truth.json").read_text())
    by_file = {s["file"]: s for s in truth["shots"]}
    assert summary["n_shots"] == len(by_file)
    assert {s["file"] for s in summary["shots"]} == set(by_file)
    assert summary["bad_shots"] == [] and all(s["status"] == "ok" for s in summary["shots"])
    for s in summary["shots"]:
        tr = by_file[s["file"]]
        assert (s["particle"], s["repetition"]) == (tr["particle"], tr["repetition"])
        assert s["impact_time_s"] == pytest.approx(tr["impact_time_s"], abs=0.5e-6), s["file"]
        assert s["striker_velocity_m_s"] == pytest.approx(tr["striker_velocity_m_s"], abs=1e-9)
    assert summary["particles"] == truth["config"]["particles"]
    assert summary["repetitions"] == list(range(1, truth["config"]["repetitions"] + 1))
    # the stitched mean map against the clean (noise-free, unfiltered) velocities at the nominal v0
    clean = truth["clean"]
    with h5py.File(out / "stitched.h5", "r") as f:
        t, v = f["map/t"][:], f["map/v"][:]
    mean = np.nanmean(v, axis=0)
    vc = np.array(clean["velocity_m_s"])
    for i in range(mean.shape[0]):
        ref = np.interp(t, clean["t_s"], vc[i], left=0.0)
        peak = np.max(np.abs(ref))
        # the 200 kHz decoder low-pass and 0.3 % noise leave ~1-2 % of the peak
        assert np.nanmax(np.abs(mean[i] - ref)) < 0.04 * peak, f"particle {i + 1}"
    e_t = np.array(summary["energy"]["t_s"])
    e = _none_to_nan(summary["energy"]["mean"])
    sim_e = _none_to_nan(summary["simulation"]["energy"]["value"])
    formed = np.isfinite(e) & np.isfinite(sim_e) & (e_t >= 0.1e-3)
    assert formed.sum() > 200
    np.testing.assert_allclose(e[formed], sim_e[formed], atol=0.03)
    if energy_near_one:
        assert np.all((e[formed] > 0.9) & (e[formed] < 1.05))
    assert summary["pulse_speed_m_s"] == pytest.approx(summary["simulation"]["pulse_speed_m_s"], rel=0.01)


def test_outputs_and_contract_keys(ar1):
    folder, out, summary, _ = ar1
    assert sorted(p.name for p in out.iterdir()) == ["figures", "report.html", "stitched.h5", "summary.json"]
    mask = os.umask(0o022)
    os.umask(mask)
    assert (out.stat().st_mode & 0o777) == 0o777 & ~mask          # shareable, not a private temp folder
    for p in [out / "summary.json", out / "stitched.h5", *(out / "figures").iterdir()]:
        assert (p.stat().st_mode & 0o777) == 0o666 & ~mask, p.name
    on_disk = json.loads((out / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"JSON has {c}"))
    assert on_disk == summary                         # the API returns what it wrote
    assert CONTRACT_KEYS <= set(summary)
    assert summary["ldvkit_version"] == ldvkit.__version__
    truth = json.loads((folder / "truth.json").read_text())
    assert summary["n_shots"] == len(truth["shots"]) == 32 * 3
    assert all(SHOT_KEYS <= set(s) for s in summary["shots"])
    assert summary["bad_shots"] == []
    assert "truth.json" in summary["ignored_files"]
    assert summary["particles"] == list(range(1, 33))
    assert summary["repetitions"] == [1, 2, 3]
    assert summary["stitching"] == "rescaled"
    with h5py.File(out / "stitched.h5", "r") as f:
        t = f["map/t"][:]
        assert f["map/v"].shape == (3, 32, t.size)
    e = summary["energy"]
    assert set(e) >= {"t_s", "mean", "std", "n"}
    assert len(e["t_s"]) == len(e["mean"]) == len(e["std"]) == len(e["n"]) == t.size
    np.testing.assert_allclose(e["t_s"], t)
    assert set(summary["pulse_speed_profile"]) >= {"particle", "speed_m_s"}
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(
        ["inventory.png", "alignment.png", "overlay.png", "surface_map.png", "frequency_map.png",
         "wavenumber_map.png", "energy.png", "pulse_speed.png", "traces_hlh.png"])


def test_ar1_report_agrees_with_truth(ar1):
    folder, out, summary, _ = ar1
    check_against_truth(folder, out, summary, energy_near_one=True)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["AR1", "R1", "AR2", "R2"])
def test_sample_data_reports_agree_with_truth(case, tmp_path):
    folder = SAMPLE_DATA / case
    if not (folder / "truth.json").is_file():
        pytest.skip(f"{folder} not present")
    state = tree_state(folder)
    summary = ldvkit.build_report(folder, tmp_path / "out", progress=False)
    check_against_truth(folder, tmp_path / "out", summary, energy_near_one=case == "AR1")
    assert tree_state(folder) == state


def test_energy_and_speed_agree_with_physics(ar1):
    _, _, summary, _ = ar1
    mean = np.array([np.nan if x is None else x for x in summary["energy"]["mean"]])
    std = np.array([np.nan if x is None else x for x in summary["energy"]["std"]])
    n = np.array(summary["energy"]["n"])
    t = np.array(summary["energy"]["t_s"])
    ok = np.isfinite(mean)
    formed = ok & (t >= 0.1e-3)                       # the pulse forms within ~60 us of the impact
    assert formed.sum() > 200                         # defined over a good part of the record
    assert np.all((mean[formed] > 0.85) & (mean[formed] < 1.05))
    assert np.all(n[ok] >= 1) and np.all(n[~ok] == 0)
    assert np.all(np.isfinite(std[ok & (n >= 2)])) and np.all(std[ok & (n >= 2)] < 0.05)
    sim = summary["simulation"]
    sim_e = np.array([np.nan if x is None else x for x in sim["energy"]["value"]])
    both = formed & np.isfinite(sim_e)
    assert both.sum() > 200
    assert np.nanmedian(mean[both]) == pytest.approx(np.nanmedian(sim_e[both]), rel=0.05)
    assert summary["pulse_speed_m_s"] == pytest.approx(sim["pulse_speed_m_s"], rel=0.03)
    # the measured width counts particles above max(0.1 % of the peak, 5 noise sigmas): noise narrows it
    assert sim["wavelength_particles"] - 1.5 <= summary["wavelength_particles"] <= sim["wavelength_particles"] + 0.5


def test_html_is_self_contained_and_embeds_every_figure(ar1):
    _, out, _, _ = ar1
    doc = (out / "report.html").read_text(encoding="utf-8")
    p = parse(doc)
    imgs = [a for t, a in p.tags if t == "img"]
    assert len(imgs) == len(list((out / "figures").iterdir()))
    embedded = set()
    for a in imgs:
        assert a["src"].startswith("data:image/png;base64,")
        embedded.add(base64.b64decode(a["src"].split(",", 1)[1]))
    for png in (out / "figures").iterdir():
        assert png.read_bytes() in embedded, png.name
    for t, a in p.tags:
        for k in ("src", "href"):
            if k in a:
                assert a[k].startswith(("data:", "#")), (t, a[k][:60])
        assert t not in ("link", "iframe", "object", "embed")
    assert p.scripts == 1
    text = " ".join(p.text)
    for section in ("Data inventory", "Alignment quality", "Surface map", "Frequency map", "Wavenumber maps",
                    "Leading-pulse energy", "Pulse speed and width", "Numerical and measured traces"):
        assert section in text


def test_folder_is_never_modified(ar1):
    folder, _, _, state = ar1
    assert tree_state(folder) == state


def test_rerun_replaces_the_report_atomically(ar1, tmp_path):
    folder, out, _, state = ar1
    dest = tmp_path / "again"
    shutil.copytree(out, dest)
    (dest / "figures" / "stale.png").write_bytes(b"old")
    rc = main(["report", str(folder), "-o", str(dest), "-q", "--no-compare-sim", "--raw", "--jobs", "1"])
    assert rc == 0
    assert not (dest / "figures" / "stale.png").exists()
    again = json.loads((dest / "summary.json").read_text())
    assert "simulation" not in again
    assert again["stitching"] == "raw" and again["options"]["jobs"] == 1
    assert sorted(os.listdir(tmp_path)) == ["again"]          # nothing left beside it
    assert tree_state(folder) == state


def test_out_inside_folder_is_refused_with_one_line(ar1, capsys):
    folder, _, _, state = ar1
    rc = main(["report", str(folder), "-o", str(folder / "report"), "-q"])
    err = capsys.readouterr().err
    assert rc != 0
    assert err.count("\n") == 1 and "inside the shot folder" in err
    assert not (folder / "report").exists()
    assert tree_state(folder) == state


def _evil_folder(root):
    """A 4-bead R2-like folder whose names and header values carry markup."""
    folder = synth.make_folder("R2", root / "evil", repetitions=2, particles=[1, 2, 3, 4], n_beads=8, seed=5)
    sub = folder / "<script>alert(1)<"
    sub.mkdir()
    files = sorted(folder.glob("p*.csv"))
    # one shot moves to '<script>alert(1)</script>.csv' (the folder supplies the slash)
    target = sub / "script>.csv"
    text = files[0].read_text().replace("# source: ", f"# source: {EVIL} ")
    target.write_text(text)
    files[0].unlink()
    # a header value and a corrupt shot whose error message quotes markup
    t1 = files[1].read_text().replace("# case: R2", f"# case: {EVIL}")
    files[1].write_text(t1)
    lines = files[2].read_text().splitlines()
    lines[15] = lines[15].split(",")[0] + f",{EVIL},0.0"
    files[2].write_text("\n".join(lines) + "\n")
    # an over-range LDV sample: read, then rejected with a reason, the report still written
    lines = files[3].read_text().splitlines()
    row = lines[400].split(",")
    lines[400] = ",".join([row[0], "inf", row[2]])
    files[3].write_text("\n".join(lines) + "\n")
    (folder / f"notes {EVIL_IMG}.txt").write_text("lab notes")
    (folder / "shots.csv").unlink(missing_ok=True)
    return folder


def test_markup_in_names_and_headers_is_escaped(tmp_path):
    folder = _evil_folder(tmp_path)
    summary = ldvkit.build_report(folder, tmp_path / "out", progress=False, compare_sim=False)
    names = {s["file"] for s in summary["shots"]}
    assert f"{EVIL}.csv" in names                             # read, and named as it is
    assert any(EVIL_IMG in f for f in summary["ignored_files"])
    bad = {b["file"]: b["reason"] for b in summary["bad_shots"]}
    assert len(bad) == 2, bad                                 # the corrupt and the saturated shot
    assert "p02_r1.csv" in bad and "not a number" in bad["p02_r1.csv"]
    assert "p02_r2.csv" in bad and "saturat" in bad["p02_r2.csv"].lower()
    assert summary["n_shots"] == 8 and summary["n_ok"] == 6
    doc = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert EVIL not in doc and EVIL_IMG not in doc
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in doc
    p = parse(doc)
    assert p.scripts == 1
    assert all(a.get("src", "data:").startswith("data:") and "onerror" not in a for t, a in p.tags)
    text = "".join(p.text)
    assert EVIL in text and EVIL_IMG in text                  # shown to the reader as text
    assert f"source: {EVIL}" not in text and f"{EVIL} ldvkit synth" in text     # header value shown, escaped
    assert f"{EVIL} (1)" in text                              # the header key 'case' with its value


def test_nothing_usable_exits_nonzero_with_one_line(tmp_path, capsys):
    folder = synth.make_folder("AR1", tmp_path / "bad", repetitions=1, particles=[1, 2], n_beads=4, seed=2)
    for f in folder.glob("p*.csv"):
        f.write_text("# ldvkit_shot: 1\nthis is not a shot\n")
    rc = main(["report", str(folder), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("\n") == 1 and err.startswith("ldvkit report: error:")
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad"]      # no temporary folder left


def test_progress_bar_and_quiet(tmp_path):
    folder = synth.make_folder("AR2", tmp_path / "d", repetitions=2, particles=[1, 2, 3], n_beads=6, seed=3)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    loud = subprocess.run([sys.executable, "-m", "ldvkit", "report", str(folder), "-o", str(tmp_path / "o1"),
                           "--no-compare-sim"], capture_output=True, text=True, env=env, timeout=300)
    assert loud.returncode == 0, loud.stderr
    assert re.search(r"\d+/\d+", loud.stderr), "a tqdm bar with counts on stderr"
    quiet = subprocess.run([sys.executable, "-m", "ldvkit", "report", str(folder), "-o", str(tmp_path / "o2"),
                            "--no-compare-sim", "-q"], capture_output=True, text=True, env=env, timeout=300)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stderr == "" and quiet.stdout == ""


def test_gap_in_the_measured_particles(tmp_path):
    """Particles 7-8 never measured: the map shows the gap, the pulse speed is fitted over every
    measured particle (the gap skipped), the other analyses use the longest run, and the simulation
    is analysed on the same particles."""
    folder = synth.make_folder("R1", tmp_path / "gap", repetitions=2, particles=[1, 2, 3, 4, 5, 6] + list(range(9, 21)),
                               n_beads=22, seed=8)
    # one shot without a known striker velocity (empty manifest cell and header value): kept, flagged
    manifest = (folder / "shots.csv").read_text().splitlines()
    manifest[1] = manifest[1].rsplit(",", 1)[0] + ","
    (folder / "shots.csv").write_text("\n".join(manifest) + "\n")
    first = folder / manifest[1].split(",")[0]
    first.write_text("\n".join("# striker_velocity_m_s: " if line.startswith("# striker_velocity_m_s:") else line
                               for line in first.read_text().splitlines()) + "\n")
    summary = ldvkit.build_report(folder, tmp_path / "out", progress=False)
    unknown = summary["shots"][0]
    assert unknown["status"] == "ok" and unknown["striker_velocity_m_s"] is None and unknown["flags"]
    assert unknown["v0_estimated_m_s"] == pytest.approx(0.94, rel=0.05)       # estimated from its trigger peak
    assert "1 shot without a stated striker velocity" in (tmp_path / "out" / "report.html").read_text()
    assert summary["particles"] == [1, 2, 3, 4, 5, 6] + list(range(9, 21))
    assert {m["particle"]: m["repetitions"] for m in summary["missing"]} == {7: [1, 2], 8: [1, 2]}
    assert any("particles 9-20" in n for n in summary["notes"])
    prof = summary["pulse_speed_profile"]
    assert prof["particle"][0] == 1 and prof["particle"][-1] == 20
    assert prof["speed_m_s"][6] is None and prof["speed_m_s"][7] is None      # particles 7, 8: no data
    assert sum(s is not None for s in prof["speed_m_s"]) >= 12
    assert summary["pulse_speed_m_s"] == pytest.approx(summary["simulation"]["pulse_speed_m_s"], rel=0.01)
    assert summary["simulation"]["n_beads"] == 22
    with h5py.File(tmp_path / "out" / "stitched.h5", "r") as f:
        v = f["map/v"][:]
        assert np.all(np.isnan(v[:, 6:8])) and not np.any(np.isnan(v[:, 8:]))
