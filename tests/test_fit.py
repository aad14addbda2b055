"""ldvkit fit: truth recovery on maps of known law, the v0-grid error, law selection, the energy budget, the CLI."""
from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

import sim
from _fitdata import experiment, fit_data, truth_map
from ldvkit.cli import main
from ldvkit.fit import DegenerateError, build_problem
from ldvkit.fit import budget as fbudget
from ldvkit.fit import data as fdata
from ldvkit.fit import engine, laws, model
from ldvkit.fit.run import _budget_entry
from ldvkit.fit.run import compute as run_compute
from ldvkit.surface import SurfaceMap

V0S = (0.94, 0.925, 0.957)                    # one impact per repetition, around the paper's 0.94 m/s


@pytest.fixture(scope="module")
def ar1_dashpot():
    return fit_data(experiment("AR1", 16), sim.Dissipation("dashpot", c=4.449), V0S, seed=0)


def test_restitution_matches_reference_numbers():
    # /work/shared/physics/dissipation.md: two 19.05 mm chrome-steel beads, c = 6 N s/m
    e = laws.restitution("dashpot", {"c": 6.0}, [0.94, 0.1], radius_m=9.525e-3, material=sim.CHROME_STEEL)
    assert e == pytest.approx([0.9866, 0.9791], abs=6e-5)
    # hysteretic: e = sqrt(eps) at every speed
    e = laws.restitution("hysteretic", {"eps": 0.9801}, [0.2, 1.5], radius_m=9.525e-3, material=sim.CHROME_STEEL)
    assert e == pytest.approx([0.99, 0.99], abs=1e-4)


def test_degenerate_free_set_is_refused(tmp_path):
    data = fit_data(experiment("AR1", 8), None, (0.94,), t_end=300e-6)
    with pytest.raises(DegenerateError, match=r"scale x v0 and E x v0\^\(1/2\)"):
        build_problem(data, "dashpot", free=["v0", "scale", "E"])
    with pytest.raises(ValueError, match="unknown parameter"):
        build_problem(data, "dashpot", free=["mass"])
    with pytest.raises(ValueError, match="no folder's chain has light beads"):
        build_problem(data, "dashpot", free=["light_diameter"])
    # the command refuses it before reading anything: exit 2
    assert main(["fit", str(tmp_path), "-o", str(tmp_path / "out"), "--free", "v0,scale,E", "-q"]) == 2
    assert main(["fit", str(tmp_path), "-o", str(tmp_path / "out"), "--free", "speed", "-q"]) == 2


def test_shared_v0_grid_error_is_far_below_the_noise():
    # shots 0.2 % apart share one simulation, Hertz-rescaled: the dissipative part's own v0 dependence is the error
    data = fit_data(experiment("AR1", 12), sim.Dissipation("dashpot", c=6.0), (0.94, 0.9421, 0.9447, 0.9376))
    exact = build_problem(data, "dashpot", v0_grid_rel=0)
    grid = build_problem(data, "dashpot")
    assert len(set(grid.tr_vgrid)) < len(set(exact.tr_vgrid))
    x = exact.x0() * np.r_[6.0 / 4.449, 1.0]
    p0, p1 = engine.evaluate(exact, [x])[0], engine.evaluate(grid, [x])[0]
    err = np.abs(p1 - p0) * exact.w                       # in units of each trace's noise sigma
    assert np.max(err) < 0.05
    assert np.sqrt(np.mean(err ** 2)) < 0.01


def test_dashpot_coefficient_recovered_with_v0_known(ar1_dashpot):
    res = engine.fit_problem(build_problem(ar1_dashpot, "dashpot"))
    c, se = res["values"][0], res["stderr"][0]
    assert res["converged"]
    assert c == pytest.approx(4.449, rel=0.05)
    assert c - 1.96 * se <= 4.449 <= c + 1.96 * se
    assert 0.9 < res["chi2_reduced"] < 1.15
    assert abs(res["values"][1]) < 3 * res["stderr"][1]        # no time offset in these maps


def test_lossless_map_gives_a_coefficient_consistent_with_zero():
    data = fit_data(experiment("AR1", 16), None, V0S, seed=4)
    res = engine.fit_problem(build_problem(data, "dashpot"))
    c, se = res["values"][0], res["stderr"][0]
    assert c - 1.96 * se <= 0.0 <= c + 1.96 * se
    assert se < 0.1                                        # and the data do constrain it (e = 0.99 is c = 4.4)


def test_drag_and_dashpot_are_separated():
    # on-site drag (tau = 20 ms, rate 50 /s) beside the dashpot: its loss grows with time, the dashpot's with contacts
    data = fit_data(experiment("AR1", 16), sim.Dissipation("dashpot", c=4.449, drag_tau=0.02), V0S, seed=0)
    pb = build_problem(data, "dashpot", drag=True)
    res = engine.fit_problem(pb)
    val = dict(zip(pb.names, res["values"]))
    se = dict(zip(pb.names, res["stderr"]))
    assert val["c"] == pytest.approx(4.449, rel=0.05) and abs(val["c"] - 4.449) < 2.5 * se["c"]
    assert val["drag_rate"] == pytest.approx(50.0, rel=0.1) and abs(val["drag_rate"] - 50) < 2.5 * se["drag_rate"]


def test_free_light_diameter_recovers_a_wrong_nominal():
    # R1's light beads 30 um larger than experiment.toml says: fixed, the diameter error biases c; free, the arrival
    # times pin the diameter (to ~1 um, against a 2.5 um prior) and c comes back
    import dataclasses
    exp = experiment("R1", 14)
    d = np.array(exp.chain.diameters_mm)
    d[d < 19] += 0.03
    true_exp = dataclasses.replace(exp, chain=dataclasses.replace(exp.chain, diameters_mm=d.tolist()))
    smap, _chain = truth_map(true_exp, sim.Dissipation("dashpot", c=4.449), V0S, seed=1)
    data = fdata.combine([fdata.from_map(smap, exp, "r1", chain=exp.chain.to_sim())])
    fixed = engine.fit_problem(build_problem(data, "dashpot"))
    pb = build_problem(data, "dashpot", free=["light_diameter"])
    res = engine.fit_problem(pb)
    val = dict(zip(pb.names, res["values"]))
    assert abs(fixed["values"][0] / 4.449 - 1) > 0.015                        # the wrong diameter biases c ...
    assert fixed["chi2_reduced"] > 1.3                                          # ... and does not fit, which the
    classical = _classical_stderr(build_problem(data, "dashpot"), fixed)        # shot-robust stderr sees: 2x the
    assert fixed["stderr"][0] > 1.5 * classical[0]                              # classical one's
    assert val["light_diameter_mm"] == pytest.approx(15.978 + 0.03, abs=0.003)  # ... found again
    assert val["c"] == pytest.approx(4.449, rel=0.02)
    assert res["chi2_reduced"] < fixed["chi2_reduced"]


def test_free_scale_recovers_a_decoder_scale_error():
    # the LDV reads 2 % high (a 1.2 degree angle error does this): with v0 known the scale is found again
    exp = experiment("AR1", 16)
    smap, chain = truth_map(exp, sim.Dissipation("dashpot", c=4.449), V0S, seed=2)
    smap.v *= 1.02
    data = fdata.combine([fdata.from_map(smap, exp, "ar1", chain=chain)])
    pb = build_problem(data, "dashpot", free=["scale"])
    res = engine.fit_problem(pb)
    val, se = dict(zip(pb.names, res["values"])), dict(zip(pb.names, res["stderr"]))
    assert abs(val["scale"] - 1.02) < 3 * se["scale"] and se["scale"] < 1e-3
    assert val["c"] == pytest.approx(4.449, rel=0.02)


def test_parallel_jacobian_and_bootstrap_match_serial(ar1_dashpot):
    pb = build_problem(ar1_dashpot, "dashpot")
    serial = engine.fit_problem(pb)
    with engine.Executor(2) as ex:
        par = engine.fit_problem(pb, ex)
        xs, n_conv = engine.bootstrap(pb, par["x"], 4, ex, seed=1)
    np.testing.assert_allclose(par["values"], serial["values"], rtol=1e-12)
    xs_serial, _ = engine.bootstrap(pb, serial["x"], 4, None, seed=1)
    np.testing.assert_allclose(xs, xs_serial, rtol=1e-9)
    # replicates scatter about the fit by about its standard error
    spread = np.std(xs[:, 0] * pb.params[0].typical)
    assert 0.2 * serial["stderr"][0] < spread < 5 * serial["stderr"][0]


def test_true_law_has_the_lowest_aic_across_three_v0_groups():
    rng = np.random.default_rng(2)
    v0s = np.repeat([0.47, 0.94, 1.88], 2) * (1 + 0.015 * rng.standard_normal(6))
    data = fit_data(experiment("AR1", 12), sim.Dissipation("kuwabara-kono", A=1.05e-7), v0s, seed=3)
    assert len(data.folders[0].groups) == 3
    aic = {law: engine.fit_problem(build_problem(data, law))["aic"]
           for law in ("dashpot", "kuwabara-kono", "hunt-crossley")}
    assert min(aic, key=aic.get) == "kuwabara-kono"
    assert sorted(aic.values())[1] - aic["kuwabara-kono"] > 10


def test_budget_matches_the_truth():
    exp = experiment("AR1", 16)
    truth = sim.Dissipation("kuwabara-kono", A=1.05e-7)
    data = fit_data(exp, truth, V0S, seed=5)
    pb = build_problem(data, "kuwabara-kono")
    res = engine.fit_problem(pb)
    b, _sim = _budget_entry(pb, data.folders[0], 0, res, None)
    assert len(b["particles"]) >= 8
    chain = exp.chain.to_sim()
    st = sim.Striker(velocity=0.94, radius=exp.striker.radius_m)
    e = {}
    for name, d in (("lossless", None), ("true", truth)):
        r = sim.simulate(chain, 900e-6, st, sample_rate=2e6, dissipation=d)
        e[name] = fbudget.energy_at_peaks(SurfaceMap.from_result(r), b["particles"])[0]
    np.testing.assert_allclose(b["redistribution"]["value"], 1 - e["lossless"], atol=0.02)
    np.testing.assert_allclose(b["dissipation"]["value"], e["lossless"] - e["true"], atol=0.01)
    # the truth's dissipation is real (not a test passed by zeros), and inside the interval at most particles
    d_true = e["lossless"] - e["true"]
    assert np.max(d_true) > 0.03
    lo, hi = (np.array(x, dtype=float) for x in b["dissipation"]["ci95"])
    assert np.mean((lo - 1e-4 <= d_true) & (d_true <= hi + 1e-4)) >= 0.7
    # measured: the map's own leading-pulse energy, near the fitted one
    m = np.array(b["measured"]["mean"], dtype=float)
    assert np.nanmax(np.abs(m - np.array(b["fitted"]["value"]))) < 0.03


def test_v0_scale_and_E_pairs_are_determined_but_the_triple_is_degenerate(ar1_dashpot):
    # any two of them are well determined (no warning) ...
    pair = engine.fit_problem(build_problem(ar1_dashpot, "dashpot", free=["v0", "scale"]))
    assert pair["warnings"] == []
    assert pair["values"][-1] == pytest.approx(1.0, abs=5 * pair["stderr"][-1])
    # ... all three (forced past the refusal) lie along the exact null direction: every correlation warned
    pb = build_problem(ar1_dashpot, "dashpot", free=["v0", "scale"])
    e0 = 210e9
    pb.params.append(model.Param("E", "Pa", "E", None, e0, 0.5 * e0, 2 * e0, e0, 1e-4))
    res = engine.fit_problem(pb, max_nfev=6)
    names = " ".join(res["warnings"])
    assert "v0_m_s" in names and "scale" in names and "E" in names
    iv, isc, ie = (pb.names.index(n) for n in ("v0_m_s[truth@0.941]", "scale", "E"))
    assert res["correlation"][iv, isc] < -0.95 and res["correlation"][iv, ie] < -0.95


@pytest.fixture(scope="module")
def synth_folder(tmp_path_factory):
    from ldvkit.synth import SynthConfig, make_folder
    folder = tmp_path_factory.mktemp("fit") / "<i>x&y"          # text from files reaches the page escaped
    make_folder("AR1", folder, repetitions=2, n_beads=12, seed=3,
                config=SynthConfig(damping=4.449, post_trigger_s=0.7e-3))
    return folder


def test_cli_writes_fit_json_html_h5(synth_folder, tmp_path):
    out = tmp_path / "fit"
    out.mkdir()                                   # an earlier fit is replaced as a whole
    (out / "fit.json").write_text("{}")
    (out / "stale.txt").write_text("old")
    assert main(["fit", str(synth_folder), "-o", str(out), "-q"]) == 0
    assert not (out / "stale.txt").exists()
    doc = json.loads((out / "fit.json").read_text())
    law = doc["laws"]["dashpot"]
    assert set(law) >= {"law", "parameters", "correlation", "chi2_reduced", "n_points", "aic", "converged", "message"}
    c = law["parameters"]["c"]
    assert set(c) == {"value", "stderr", "ci95", "unit"} and c["unit"] == "N s/m"
    assert c["value"] == pytest.approx(4.449, rel=0.05)
    # the stderr: shot-robust statistics and the beads' diameters within the default 0.0025 mm, in quadrature
    parts = law["stderr_parts"]["c"]
    assert law["stderr_method"] == "shot-robust" and parts["diameter"] > 0
    assert c["stderr"] == pytest.approx(math.hypot(parts["statistical"], parts["diameter"]), rel=1e-12)
    assert c["ci95"] == pytest.approx([c["value"] - 1.96 * c["stderr"], c["value"] + 1.96 * c["stderr"]], rel=1e-12)
    assert doc["best_law"] == "dashpot"
    b = doc["energy_budget"]
    assert set(b) >= {"particles", "measured", "lossless", "fitted", "redistribution", "dissipation"}
    assert set(b["measured"]) >= {"mean", "std", "n"}
    for k in ("lossless", "fitted", "redistribution", "dissipation"):
        assert len(b[k]["value"]) == len(b["particles"]) and len(b[k]["ci95"]) == 2
    html = (out / "fit.html").read_text()
    assert html.count("<script>") == 1 and "data:image/png;base64," in html
    assert "<i>x&y" not in html and "&lt;i&gt;x&amp;y" in html
    assert "of which diameters" in html and "+- 0.0025 mm" in html     # the page names both parts of the stderr
    with h5py.File(out / "fit.h5") as h:
        assert h.attrs["best_law"] == "dashpot"
        assert h["dashpot/v"].shape[0] == 12
        assert h["dashpot"].attrs["c"] == pytest.approx(c["value"])
    # a folder that is not a fit is refused (exit 1), before anything is computed, and left alone
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    assert main(["fit", str(synth_folder), "-o", str(other), "-q"]) == 1
    assert (other / "keep.txt").exists()


def test_cli_nothing_usable_exits_1(tmp_path, synth_folder):
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "experiment.toml").write_text((synth_folder / "experiment.toml").read_text())
    assert main(["fit", str(empty), "-o", str(tmp_path / "out"), "-q"]) == 1


@pytest.mark.slow
def test_report_with_fit_section(synth_folder, tmp_path):
    from ldvkit.report.build import build_report
    out = tmp_path / "rep"
    summary = build_report(synth_folder, out, fit="dashpot", jobs=1, progress=False)
    assert summary["fit"]["best_law"] == "dashpot"
    assert summary["fit"]["parameters"]["c"]["value"] == pytest.approx(4.449, rel=0.05)
    html = (out / "report.html").read_text()
    assert "Dissipation fit (dashpot)" in html and 'id="fig-fit_budget"' in html
    doc = json.loads((out / "fit.json").read_text())
    assert doc["energy_budget"]["particles"] == summary["fit"]["energy_budget"]["particles"]


@pytest.mark.slow
def test_pipeline_three_v0_groups_recover_the_law_its_coefficient_and_the_budget(tmp_path):
    # the whole pipeline (synth shots: trigger, 45 deg LDV, low-pass, ADC, alignment), three striker velocities in one
    # folder, Kuwabara-Kono truth
    from ldvkit.synth import SynthConfig, make_folder
    folder = tmp_path / "kk3"
    truth = sim.Dissipation("kuwabara-kono", A=1.05e-7)
    make_folder("AR1", folder, repetitions=3, n_beads=12, seed=7,
                config=SynthConfig(dissipation=truth, v0_groups_m_s=(0.47, 0.94, 1.88), post_trigger_s=0.8e-3))
    doc, data, problems, results, _sims = run_compute([folder], law=["dashpot", "kuwabara-kono", "hunt-crossley"],
                                                      bootstrap=30)
    assert [round(g["v0_m_s"], 1) for g in data.folders[0].groups] == [0.5, 0.9, 1.9]
    aic = {n: doc["laws"][n]["aic"] for n in ("dashpot", "kuwabara-kono", "hunt-crossley")}
    assert doc["best_law"] == "kuwabara-kono"
    assert sorted(aic.values())[1] - aic["kuwabara-kono"] > 10
    a = doc["laws"]["kuwabara-kono"]["parameters"]["A"]
    assert a["value"] == pytest.approx(1.05e-7, rel=0.05)
    assert a["ci95"][0] <= 1.05e-7 <= a["ci95"][1]                    # the bootstrap interval
    # the budget (at experiment.toml's nominal, the first group) against the true law's own simulation
    b = doc["energy_budget"]
    exp = data.folders[0].experiment
    st = sim.Striker(velocity=exp.striker.velocity_m_s, radius=exp.striker.radius_m)
    e = {}
    for name, d in (("lossless", None), ("true", truth)):
        r = sim.simulate(exp.chain.to_sim(), 900e-6, st, sample_rate=2e6, dissipation=d)
        e[name] = fbudget.energy_at_peaks(SurfaceMap.from_result(r), b["particles"])[0]
    np.testing.assert_allclose(b["redistribution"]["value"], 1 - e["lossless"], atol=0.02)
    np.testing.assert_allclose(b["dissipation"]["value"], e["lossless"] - e["true"], atol=0.01)


@pytest.mark.slow
def test_dask_executor_gives_the_serial_fit(ar1_dashpot):
    pytest.importorskip("distributed")
    pb = build_problem(ar1_dashpot, "dashpot")
    serial = engine.fit_problem(pb)
    with engine.Executor(scheduler="local") as ex:
        assert ex.parallel and ex.workers >= 1
        res = engine.fit_problem(pb, ex)
    np.testing.assert_allclose(res["values"], serial["values"], rtol=1e-12)


@pytest.mark.slow
def test_bundled_dissipative_sample_gives_its_truth():
    from pathlib import Path
    folder = Path(__file__).resolve().parent.parent / "sample_data" / "AR1_dissipative"
    if not (folder / "truth.json").is_file():
        pytest.skip("sample_data/AR1_dissipative not generated (sh sample_data/make_sample_data.sh)")
    truth = json.loads((folder / "truth.json").read_text())["config"]["damping"]
    doc = run_compute([folder], law="dashpot", bootstrap=20)[0]
    c = doc["laws"]["dashpot"]["parameters"]["c"]
    assert c["value"] == pytest.approx(truth, rel=0.05)
    assert c["ci95"][0] <= truth <= c["ci95"][1]
    b = doc["energy_budget"]
    assert b["dissipation"]["value"][-1] > 0.05 and b["redistribution"]["value"][-1] < 0.02      # AR1: loss, no cascade


def _classical_stderr(pb, res):
    """The classical stderr of a fit (physical units), computed here: ``(J^T J)^-1``, scaled by chi2_reduced > 1."""
    cov_i = np.linalg.pinv(res["J"].T @ res["J"])
    return np.sqrt(np.diag(cov_i) * max(res["chi2_reduced"], 1.0)) * np.array([q.typical for q in pb.params])


def _clustered_line(rng, n_traces, n_per, offset_sd):
    """A straight line through n_traces traces of n_per unit-noise samples, each trace shifted by its own
    random offset (the per-shot error a trace's samples share): (J, r, trace, x_hat) of its least squares."""
    t = np.tile(np.linspace(-1.0, 1.0, n_per), n_traces)
    trace = np.repeat(np.arange(n_traces), n_per)
    slope_of_trace = rng.normal(0.0, offset_sd, n_traces)            # a per-trace tilt: correlated in the trace
    y = 2.0 + 3.0 * t + slope_of_trace[trace] * t + rng.standard_normal(t.size)
    J = -np.column_stack([np.ones_like(t), t])                        # residual = y - (a + b t)
    x = np.linalg.lstsq(-J, y, rcond=None)[0]
    return J, y + J @ x, trace, x


def _stderrs(J, r, trace):
    n, k = J.shape
    cov_i = np.linalg.inv(J.T @ J)
    classical = np.sqrt(np.diag(cov_i) * np.sum(r ** 2) / (n - k))
    robust, g = engine.shot_robust_covariance(cov_i, J, r, trace, n)
    return classical, np.sqrt(np.diag(robust)), g


def test_shot_robust_stderr_is_the_true_spread_when_a_shot_shares_its_error():
    # 80 traces of 60 samples, each trace tilted by its own error of 0.3 per unit t: the slope's real spread over
    # 400 realisations is ~1.6x what (J^T J)^-1 chi2_red says; the shot-robust stderr is the real one
    rng = np.random.default_rng(3)
    fits = [_clustered_line(rng, 80, 60, 0.3) for _ in range(400)]
    spread = np.std([f[3][1] for f in fits])
    classical, robust, g = zip(*(_stderrs(*f[:3]) for f in fits))
    assert g[0] == 80
    assert np.mean(classical, axis=0)[1] < 0.7 * spread                  # optimistic
    assert np.mean(robust, axis=0)[1] == pytest.approx(spread, rel=0.1)
    z = np.array([(f[3][1] - 3.0) / se[1] for f, se in zip(fits, robust)])
    assert 0.92 < np.mean(np.abs(z) < 1.96) < 0.98                       # 95 % coverage


def test_shot_robust_stderr_equals_the_classical_on_white_noise():
    rng = np.random.default_rng(4)
    classical, robust, _ = zip(*(_stderrs(*_clustered_line(rng, 80, 60, 0.0)[:3]) for _ in range(200)))
    np.testing.assert_allclose(np.mean(robust, axis=0), np.mean(classical, axis=0), rtol=0.03)


def test_fit_reports_the_shot_robust_stderr_never_below_the_classical(ar1_dashpot):
    pb = build_problem(ar1_dashpot, "dashpot")
    res = engine.fit_problem(pb)
    assert res["stderr_method"] == "shot-robust" and res["n_clusters"] == pb.tr_folder.size
    assert np.all(res["stderr"] >= _classical_stderr(pb, res) * (1 - 1e-12))


def test_shot_jitter_widens_the_stderr_of_a_synth_folder(tmp_path):
    # the whole pipeline: each synthetic shot keeps its own impact-time error (~0.1 us), which moves the whole trace,
    # so the classical stderr is optimistic (25 of 30 such folders held the truth in its 95 % interval, docs/DESIGN.md)
    from ldvkit.synth import SynthConfig, make_folder
    make_folder("AR1", tmp_path / "f", repetitions=5, n_beads=16, seed=128,
                config=SynthConfig(dissipation=sim.Dissipation("dashpot", c=4.449), post_trigger_s=0.8e-3))
    data = fdata.load([tmp_path / "f"])
    pb = build_problem(data, "dashpot")
    res = engine.fit_problem(pb)
    classical = _classical_stderr(pb, res)[0]
    c, se = res["values"][0], res["stderr"][0]
    assert res["stderr_method"] == "shot-robust" and res["n_clusters"] == pb.tr_folder.size == 75  # 15 x 5 windows
    assert abs(c - 4.449) > 1.96 * classical                  # this folder: the classical interval misses the truth
    assert abs(c - 4.449) < 1.96 * se                         # the shot-robust one holds it


def test_diameter_sensitivity_predicts_the_refit_of_a_chain_with_one_bead_off():
    # the same shots (same noise) from a chain whose bead 6 (light) is 10 um larger than experiment.toml says: the
    # coefficient the fit then finds moved by what diameter_sensitivity predicts for that bead
    import dataclasses
    exp = experiment("R1", 14)
    law = sim.Dissipation("dashpot", c=4.449)
    d = np.array(exp.chain.diameters_mm)
    d[5] += 0.01
    off_exp = dataclasses.replace(exp, chain=dataclasses.replace(exp.chain, diameters_mm=d.tolist()))
    fits = []
    for true_exp in (exp, off_exp):
        smap, _chain = truth_map(true_exp, law, V0S, seed=2)
        pb = build_problem(fdata.combine([fdata.from_map(smap, exp, "r1", chain=exp.chain.to_sim())]), "dashpot")
        fits.append((pb, engine.fit_problem(pb)))
    (pb, res), (_pb, moved) = fits
    A = engine.diameter_sensitivity(pb, res["x"], res["J"], 0.0025)
    assert A.shape == (pb.x0().size, 14)
    predicted = A[0, 5] * 0.01 * pb.params[0].typical
    actual = moved["values"][0] - res["values"][0]
    assert abs(predicted) > 0.3 * res["stderr"][0]       # 10 um: 0.4 of the statistical error (the same noise in both)
    assert actual == pytest.approx(predicted, rel=0.2)
    cov = engine.diameter_covariance(pb, res["x"], res["J"], 0.0025)
    np.testing.assert_allclose(cov, A @ A.T * 0.0025 ** 2 / 3, rtol=1e-9)


def test_bootstrap_interval_widened_by_the_error_the_replicates_cannot_see():
    samples = np.random.default_rng(0).normal(2.0, 0.1, 400)
    lo, hi = np.percentile(samples, [2.5, 97.5])
    assert engine.ci95_from(2.0, 0.1, samples) == pytest.approx([lo, hi])
    wide = engine.ci95_from(2.0, 0.1, samples, extra_se=0.1)
    assert wide == pytest.approx([2.0 - math.hypot(2.0 - lo, 0.196), 2.0 + math.hypot(hi - 2.0, 0.196)])
    assert wide[1] - wide[0] == pytest.approx(np.sqrt(2) * (hi - lo), rel=0.05)   # equal parts: sqrt 2 wider


def test_law_entry_stderr_is_both_parts_with_and_without_bootstrap():
    # fit.json's stderr is hypot(statistical, diameter) either way; with --bootstrap the statistical part is the
    # replicates' spread (not the Jacobian's), and the interval the percentiles widened by the diameters' part
    from types import SimpleNamespace
    from ldvkit.fit.run import _law_entry
    pb = SimpleNamespace(names=["c"], law="dashpot", params=[SimpleNamespace(name="c", typical=2.0, unit="N s/m")])
    res = {"values": np.array([4.0]), "stderr": np.array([0.05]), "stderr_statistical": np.array([0.03]),
           "stderr_diameter": np.array([0.04]), "correlation": np.eye(1), "chi2_reduced": 1.0, "n_points": 10,
           "aic": 3.0, "converged": True, "message": "", "cov_scaled": False, "stderr_method": "shot-robust",
           "nfev": 5, "warnings": []}
    plain = _law_entry(pb, res)
    assert plain["parameters"]["c"]["stderr"] == pytest.approx(0.05)
    assert plain["stderr_parts"]["c"] == pytest.approx({"statistical": 0.03, "diameter": 0.04})
    boot = np.random.default_rng(1).normal(2.0, 0.06, (400, 1))           # internal units: x typical = 4 +- 0.12
    e = _law_entry(pb, res, boot)
    spread = float(np.std(boot[:, 0] * 2.0, ddof=1))
    assert e["stderr_method"] == "bootstrap" and e["stderr_parts"]["c"]["statistical"] == pytest.approx(spread)
    assert e["parameters"]["c"]["stderr"] == pytest.approx(math.hypot(spread, 0.04))
    lo, hi = np.percentile(boot[:, 0] * 2.0, [2.5, 97.5])
    assert e["parameters"]["c"]["ci95"] == pytest.approx([4.0 - math.hypot(4.0 - lo, 0.0784),
                                                          4.0 + math.hypot(hi - 4.0, 0.0784)])
