"""``ldvkit paper``: the reproduction's physics pieces against known answers, and one --quick run end to end.

The quick run (module fixture, ~1 min on two busy cores) is checked for its outputs (names, keys,
layout), for the claims that a quick run must reproduce, and in a real headless Chromium.
"""
import json
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

import sim
from ldvkit import cli
from ldvkit.paper import CLAIM_IDS, FIGURES, cases, scan, widths
from ldvkit.paper._common import HEAVY_RADIUS_M
from ldvkit.sweep import metrics as sweep_metrics
from ldvkit.paper.aliasing import demonstration
from ldvkit.paper.page import render_page

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium")
                 if p and os.path.exists(p)), None)


# ----------------------------------------------------------------------------------------------- physics
def test_dispersion_factor_matches_the_linear_dimer_acoustic_branch():
    """D(e) = 4(1-e+e^2)/(1+e)^2 is the k^4 coefficient of the dimer's acoustic branch over the monomer's."""
    K, a, M = 1.0, 1.0, 1.0
    for e in (1.0, 0.59, 0.3428, 0.1, 0.02):
        m1, m2 = M, e * M
        k = np.linspace(1e-3, 2e-2, 20)
        A, B = 1 / m1 + 1 / m2, 4 / (m1 * m2)
        w2 = K * (A - np.sqrt(A * A - B * np.sin(k * a) ** 2))          # exact acoustic branch, cell 2a
        c2 = 2 * K * a * a / (m1 + m2)
        coef = np.polyfit(k ** 2, w2 / (c2 * k ** 2), 1)[0]             # w^2 = c^2 k^2 (1 - gamma k^2)
        gamma_dimer = -coef
        assert gamma_dimer / (a * a / 12) == pytest.approx(float(widths.dimer_dispersion_factor(e)), rel=1e-4)


def test_analytic_width_limits():
    assert float(widths.analytic_width(1.0)) == pytest.approx(5 * np.pi / np.sqrt(10), rel=1e-12)   # 4.967
    assert float(widths.analytic_width(1e-9)) == pytest.approx(2 * 5 * np.pi / np.sqrt(10), rel=1e-6)  # 9.93
    assert float(widths.analytic_width(0.34285) / widths.analytic_width(1.0)) == pytest.approx(1.31, abs=0.01)


@pytest.mark.parametrize("k_over_pi, expected", [(0.5, [0.5]), (0.48, [0.48, 0.52])])
def test_aliasing_demonstrations(k_over_pi, expected):
    d = demonstration(k_over_pi)
    for mode in ("heavy", "light", "mixed"):
        got = d[f"peaks_{mode}"] / np.pi
        assert got.size == len(expected), (mode, got)
        assert np.allclose(got, expected, atol=0.005), (mode, got)


def test_scan_locates_known_extrema_of_an_analytic_curve():
    """Maxima reaching 1 at known mass ratios, minima (0.7) half-way in log between: grid + refinement + parabolas."""
    true_max = np.array([1.0, 0.3428, 0.1548, 0.0901])
    edges = np.log(np.concatenate([true_max, [0.0901 ** 2 / 0.1548]]))[::-1]       # ascending log

    def f(x):
        lx = np.log(x)
        i = np.clip(np.searchsorted(edges, lx) - 1, 0, edges.size - 2)
        phase = (lx - edges[i]) / (edges[i + 1] - edges[i])
        return 1 - 0.3 * np.sin(np.pi * phase) ** 2
    x = scan.coarse_points(40, 0.07, 1.0)
    y = f(x)
    for r, n_new in enumerate((6, 4)):
        new = scan.refine_points(x, y, n_new, round_index=r)
        x = np.concatenate([x, new])
        y = np.concatenate([y, f(new)])
        o = np.argsort(x)
        x, y = x[o], y[o]
    loc = scan.locate_extrema(x, y)
    got = [d["mass_ratio"] for d in loc["anti_resonances"]]
    assert np.allclose(got, true_max, rtol=2e-3)      # asymmetric curvature on the two sides: ~1e-3 bias
    mids = np.exp(0.5 * (np.log(true_max[:-1]) + np.log(true_max[1:])))
    assert np.allclose([d["mass_ratio"] for d in loc["resonances"]], mids, rtol=2e-3)
    assert all(d["kept_fraction"] == pytest.approx(0.7, abs=1e-3) for d in loc["resonances"])


def test_scan_ignores_a_bump_that_does_not_reach_one():
    x = np.geomspace(0.2, 1, 60)
    lx = np.log(x)
    y = 1 - 0.9 * np.exp(-((lx - np.log(0.5)) / 0.3) ** 2) + 0.3 * np.exp(-((lx - np.log(0.5)) / 0.05) ** 2)
    loc = scan.locate_extrema(x, y)
    assert [round(d["mass_ratio"], 3) for d in loc["anti_resonances"]] == [1.0]
    assert any(d["kind"] == "maximum" for d in loc["other_extrema"])


@pytest.mark.parametrize("mass_ratio, low, high", [(1.0, 0.99999, 1.00001), (0.3428, 0.9999, 1.00001),
                                                   (0.59, 0.0, 0.5)])
def test_lead_ratio_metric_on_simulated_chains(mass_ratio, low, high):
    ch = sim.diatomic_chain(136, HEAVY_RADIUS_M, mass_ratio=mass_ratio)
    res = sim.simulate(ch, t_end=4e-3, dt=1.25e-7, method="rkn4", sample_rate=250e3)
    out = sweep_metrics.scan_metric(res, None)
    assert low <= out["lead_ratio"] <= high
    assert 0 < out["E_lead_a"] <= 1.0


def test_energy_by_particle_is_the_mean_over_the_centred_times():
    centre = np.array([np.nan, 1, 1, 2, 2, 2, 4])
    curve = np.array([np.nan, 0.5, 0.7, 0.1, 0.2, 0.3, 0.9])
    p, e = cases.energy_by_particle(curve, centre, 5)
    assert p.tolist() == [1, 2, 4]
    assert np.allclose(e, [0.6, 0.2, 0.9])


def test_page_escapes_text_from_data():
    bad = "<script>alert(1)</script>"
    png = bytes.fromhex("89504e470d0a1a0a")
    results = {"scan": {"located": {"anti_resonances": [], "resonances": [], "other_extrema": []},
                        "mass_ratio": [], "engine": bad},
               "width": {"simulated": [], "synthetic": []}}
    claims = [{"id": "x", "claim": bad, "expected": bad, "value": {"why": bad}, "pass": False}]
    meta = {"ldvkit_version": "0", "quick": True, "notes": [bad], "settings": {"k": bad}, "engine": bad, "jobs": 1,
            "measured_source": bad, "machine": bad}
    html = render_page(results, claims, {n: png for n in FIGURES}, meta)
    assert "<script>alert" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html


def test_refuses_a_foreign_output_folder(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    with pytest.raises(ValueError, match="not empty"):
        cli.main(["paper", "-o", str(tmp_path), "--quick", "-q", "--debug"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


def test_refuses_an_output_folder_inside_the_measured_data(tmp_path):
    m = tmp_path / "m"
    (m / "R1").mkdir(parents=True)
    shutil.copy(os.path.join(os.path.dirname(__file__), "..", "..", "sample_data", "R1", "experiment.toml"), m / "R1")
    with pytest.raises(ValueError, match="inside"):
        cli.main(["paper", "-o", str(m / "R1" / "out"), "--quick", "-q", "--measured", str(m), "--debug"])
    assert sorted(p.name for p in (m / "R1").iterdir()) == ["experiment.toml"]


def test_refuses_a_measured_folder_without_shot_folders(tmp_path):
    (tmp_path / "m").mkdir()
    with pytest.raises(ValueError, match="holds none of the shot folders"):
        cli.main(["paper", "-o", str(tmp_path / "out"), "--quick", "-q", "--measured", str(tmp_path / "m"),
                  "--debug"])
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------------- --quick run
@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "out"
    assert cli.main(["paper", "-o", str(out), "--quick", "-q", "-j", "2"]) == 0
    return out


def test_quick_writes_every_output(quick):
    assert sorted(p.name for p in (quick / "figures").iterdir()) == sorted(f"{n}.png" for n in FIGURES)
    for n in FIGURES:
        assert (quick / "figures" / f"{n}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (quick / "paper.html").read_text()
    assert html.count('src="data:image/png;base64,') == len(FIGURES)
    assert "http://" not in html.replace("http://www.w3.org", "") and "https://" not in html


def test_quick_claims_json(quick):
    claims = json.loads((quick / "claims.json").read_text())
    assert [c["id"] for c in claims] == list(CLAIM_IDS)
    for c in claims:
        assert set(c) == {"id", "claim", "expected", "value", "pass"}
        assert isinstance(c["pass"], bool)
    by = {c["id"]: c for c in claims}
    # what even the quick run reproduces (the physics it computes in full)
    for cid in ("energy_conservation", "ar1_energy_constant", "ar2_energy_constant", "r1_loss_by_80", "aliasing_single_at_pi_half",
                "aliasing_pair_at_048pi", "speed_force_one_sixth", "ar2_train_any_striker", "massratio_extrema",
                "measured_matches_numerical"):
        assert by[cid]["pass"], by[cid]
    # what it cannot (no AR5..AR8 in a quick scan) is reported, not hidden
    assert by["massratio_reference_ar2_ar8"]["pass"] is False
    assert by["width_grows_as_ratio_falls"]["value"]["why"]
    assert abs(by["speed_force_one_sixth"]["value"]["exponent"] - 1 / 6) < 0.005


def test_quick_data_h5_layout(quick):
    with h5py.File(quick / "data.h5", "r") as f:
        assert f.attrs["format_version"] == 1 and bool(f.attrs["quick"])
        for case in ("AR1", "R1", "AR2", "R2"):
            g = f["cases"][case]
            for sub in ("energy", "surface", "inset", "freq", "wavenumber", "tail"):
                assert sub in g, (case, sub)
            v = g["surface"]["v"]
            assert v.shape == (g["surface"]["particles"].size, g["surface"]["t_s"].size)   # time last
        located = json.loads(f["scan"].attrs["located"])
        assert located["anti_resonances"][0]["mass_ratio"] == pytest.approx(1.0)
        assert f["scan"]["mass_ratio"].size == f["scan"]["kept_fraction"].size >= 28
        assert set(f["measured"]) == {"AR1", "R1", "AR2", "R2"}
        assert "peak_forces_N" in f["striker"]["points"]["00"]


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install -y chromium)")
def test_quick_page_in_chromium(quick, tmp_path):
    profile = tmp_path / "profile"
    profile.mkdir()
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           f"--user-data-dir={profile}", "--virtual-time-budget=10000", "--dump-dom", (quick / "paper.html").as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f'data-figures-ready="{len(FIGURES)}"' in r.stdout


@pytest.mark.slow
def test_full_run_reproduces_the_located_anti_resonances_and_widths(tmp_path):
    """The full reproduction (~2-4 min on two cores): AR2..AR8 to 3 digits of the reference, widths 5 -> 10."""
    out = tmp_path / "full"
    assert cli.main(["paper", "-o", str(out), "-q", "-j", "2"]) == 0
    by = {c["id"]: c for c in json.loads((out / "claims.json").read_text())}
    for cid in ("massratio_extrema", "massratio_reference_ar2_ar8", "width_grows_as_ratio_falls",
                "ar1_width_about_5", "speed_force_one_sixth", "r2_continuous_decay", "ar2_train_grows_with_striker"):
        assert by[cid]["pass"], by[cid]
    ws = by["width_grows_as_ratio_falls"]["value"]["widths"]
    assert ws[1] / ws[0] == pytest.approx(1.31, abs=0.03)          # AR2/AR1, as 4.97 sqrt(D) predicts


def test_dask_executor_runs_the_scan_metric_through_the_sweep_engine():
    """--scheduler local: the paper's own tasks and the sweep engine's points on one Dask executor."""
    pytest.importorskip("distributed")
    from ldvkit.paper import build
    with build._executor(1, "local") as (ex, engine):
        assert engine.startswith("dask")
        assert ex.submit(widths.analytic_width, 1.0).result() == pytest.approx(4.967, abs=1e-3)
        df, errors = build._sweep({"mass_ratio": [1.0]}, ex, case="AR1", n_beads=136, energy_at=(40,), t_end=4e-3,
                                  metrics=[sweep_metrics.scan_metric], sample_rate=250e3, dt=1.25e-7, method="rkn4")
    assert errors == []
    assert float(df["lead_ratio"].iloc[0]) == pytest.approx(1.0, abs=1e-5)


def test_quick_claims_unchanged_by_the_redesign(quick):
    """claims.json is the one made before the issue-20 redesign (tests/data/refactor_baseline.json.gz),
    except the leading-pulse speeds, whose arrival rule became the report's (README, "Which pulse speed")."""
    from _baseline import compare, load
    got = {c["id"]: c for c in json.loads((quick / "claims.json").read_text())}
    want = {c["id"]: c for c in load()["paper_quick"]}
    diff = compare(got, want, allowed=("speed_force_one_sixth/value",))
    assert not diff, "\n".join(diff[:20])
