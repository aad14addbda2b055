"""ldvkit.sweep metrics on known cases: energy kept (AR1) and lost (R1, R2), Nesterenko's speed, the
supplement's width and solitary-wave trains, and the v0 axis = a re-simulation (Hertz rescaling)."""
import dataclasses

import numpy as np
import pytest

import sim
from ldvkit import sweep
from ldvkit.analysis import nesterenko_speed
from ldvkit.sweep import metrics as M

# light diameters (mm) of the paper chains; heavy 19.05 mm
AR1, R1, R2 = 19.05, 15.978, 11.839


@pytest.fixture(scope="module")
def chains():
    df = sweep.run({"light_diameter_mm": [AR1, R1, R2]}, case="AR1", n_beads=100, energy_at=[10, 40, 80], jobs=1)
    assert list(df["status"]) == ["ok"] * 3, list(df["error"])
    return df


def test_ar1_keeps_the_leading_pulse_energy(chains):
    ar1 = chains.iloc[0]
    for p in (10, 40, 80):
        assert 0.985 < ar1[f"E_lead_p{p}"] < 1.0           # 7 particles hold ~99 % of E0 (the rest: tail)
    assert ar1["E_lead_p80"] / ar1["E_lead_p10"] == pytest.approx(1.0, abs=2e-3)
    assert ar1["energy_error"] < 1e-7


def test_resonant_chains_lose_energy(chains):
    r1, r2 = chains.iloc[1], chains.iloc[2]
    for row in (r1, r2):
        assert row["E_lead_p10"] > row["E_lead_p40"] > row["E_lead_p80"]
    assert r1["E_lead_p80"] < 0.3                             # R1: the strongest attenuation
    assert r2["E_lead_p80"] < 0.92 * chains.iloc[0]["E_lead_p80"]


def test_ar1_speed_is_nesterenkos(chains):
    ar1 = chains.iloc[0]
    F_m = chains.attrs["arrays"][0]["peak_forces_N"]
    assert ar1["n_pulses"] == 1 and F_m.size == 1              # one solitary wave (striker = bead)
    V_s = nesterenko_speed(F_m[0], 19.05e-3)
    # Nesterenko's long-wave (continuum) formula is ~1-2 % off a discrete chain's wave (test_sim uses 2 %)
    assert ar1["speed_m_s"] == pytest.approx(V_s, rel=0.02)


def test_sweep_speed_is_the_reports_speed_on_the_same_beads():
    """One speed definition (issue 20): the sweep's speed_m_s and analysis.pulse_speed of the simulation's map over
    the beads the sweep names are one number (they were 1.6 % apart: peak times against half-maximum arrivals)."""
    from ldvkit import SurfaceMap, analysis
    from ldvkit.sweep.runner import run_task
    p = sweep.resolve_points({"mass_ratio": [0.59]}, case="R1", n_beads=80, energy_at=[10])[0]
    res = run_task([p], [], p.v0, store_maps=True)[0]["result"]
    out = M.pulse_speed(res, p)
    first, last = out[M.BEADS_KEY]["speed_m_s"]
    m = SurfaceMap.from_result(res)
    report = analysis.pulse_speed(m, particles=(first, last))
    assert out["speed_m_s"] == pytest.approx(report.pulse_speed_m_s, rel=1e-12)
    assert list(report.particles_used) == list(range(first, last + 1))
    by_peak = analysis.pulse_speed(m, particles=(first, last), arrival="peak").pulse_speed_m_s
    assert abs(by_peak / out["speed_m_s"] - 1) > 1e-3          # the rule matters: peak times give another speed
    # the named option of the one fit: the sweep's first passages with arrival="peak" give the peak speed
    assert M._fit_speed(res, first, last, arrival="peak") == pytest.approx(by_peak, rel=1e-12)


def test_ar1_width_is_about_five_particles(chains):
    w = chains.iloc[0]["width_particles"]
    assert 5.0 < w < 6.5                                      # supplement V: "slightly larger than five"
    assert chains.iloc[2]["width_particles"] > w              # wider at lower mass ratio (AR2/R2 side)


def test_heavier_striker_makes_a_solitary_wave_train():
    df = sweep.run({"striker_mass_ratio": [1.0, 4.0]}, case="AR2", n_beads=120, energy_at=[10], jobs=1,
                   metrics=["n_pulses", "speed_m_s"])
    assert list(df.columns[-5:-3]) == ["n_pulses", "speed_m_s"]           # in the order asked
    n1, n4 = df["n_pulses"]
    assert n4 > n1 >= 1
    train = df.attrs["arrays"][1]["peak_forces_N"]
    assert np.all(train > M.FORCE_THRESHOLD_N) and train.size == n4
    assert np.all(np.diff(train[:4]) < 0)                      # ordered by amplitude: faster waves lead


def test_v0_axis_equals_a_resimulation():
    """Every v0 of an axis is the exact Hertz rescaling of one simulation at the highest v0: a fresh run at
    the same scaled dt and sample rate gives the same metrics to 1e-9 relative."""
    v0s = [0.3, 0.94, 2.5]
    df = sweep.run({"mass_ratio": [0.5], "v0": v0s}, n_beads=60, energy_at=[10, 40], jobs=1)
    assert list(df["status"]) == ["ok"] * 3
    p_ref = sweep.resolve_points({"mass_ratio": [0.5]}, v0=max(v0s), n_beads=60, energy_at=[10, 40])[0]
    chain = p_ref.chain()
    t_end_ref = M.default_t_end(p_ref)
    for row, v in enumerate(v0s[:-1]):
        f = sim.hertz_factors(v, max(v0s))
        res = sim.simulate(chain, t_end_ref * f.t, p_ref.striker(v0=v), dt=1e-7 * f.t, sample_rate=250e3 / f.t)
        pt = dataclasses.replace(p_ref, v0=v, index=row, t_end=t_end_ref * f.t)
        direct = {}
        for fn in M.METRICS.values():
            direct.update({k: v for k, v in fn(res, pt).items() if k not in (M.BEADS_KEY, M.NOTES_KEY)})
        got = df.iloc[row]
        for k, val in direct.items():
            if k == "peak_forces_N":
                np.testing.assert_allclose(df.attrs["arrays"][row][k], val, rtol=1e-9)
            elif k == "energy_error":                          # ~1e-8 itself: compare absolutely
                assert got[k] == pytest.approx(val, abs=1e-12)
            else:
                assert got[k] == pytest.approx(val, rel=1e-9), k
        assert got["E_lead_p40"] == pytest.approx(df.iloc[-1]["E_lead_p40"], rel=1e-9)   # E/E0 is v0-free
        assert got["speed_m_s"] / df.iloc[-1]["speed_m_s"] == pytest.approx(1.0 / f.t, rel=1e-9)   # V ~ v0^(1/5)
        np.testing.assert_allclose(df.attrs["arrays"][row]["peak_forces_N"],
                                   df.attrs["arrays"][2]["peak_forces_N"] * f.F, rtol=1e-9)     # F ~ v0^(6/5)


def test_v0_axis_costs_one_simulation(monkeypatch):
    calls = []
    real = sim.simulate

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(sim, "simulate", counting)
    df = sweep.run({"mass_ratio": [1.0, 0.5], "v0": list(np.linspace(0.5, 2.0, 7))}, n_beads=30, energy_at=[10],
                   jobs=1, metrics=["energy_error"])
    assert len(df) == 14 and len(calls) == 2
    # without E_lead the energy_at particles are neither needed nor checked (P = 40 > 12 - 3 would be refused)
    sweep.run({"mass_ratio": [1.0]}, n_beads=12, energy_at=[40], jobs=1, metrics=["energy_error"])
    with pytest.raises(sweep.GridError, match="E_lead_p40"):
        sweep.run({"mass_ratio": [1.0]}, n_beads=12, energy_at=[40], jobs=1, metrics=["E_lead"])


def test_custom_metric_and_registry():
    df = sweep.run({"mass_ratio": [1.0]}, n_beads=30, energy_at=[10], jobs=1,
                   metrics=["energy_error", striker_rebound])
    assert df.iloc[0]["striker_v_t0"] == 0.94 and df.iloc[0]["striker_mass_ratio"] == 1.0
    assert "mean_v_trace" not in df.columns and df.attrs["arrays"][0]["mean_v_trace"].shape == (30,)
    with pytest.raises(ValueError, match="module-level"):
        sweep.run({"mass_ratio": [1.0]}, n_beads=30, energy_at=[10], jobs=1, metrics=[lambda r, p: {}])
    with pytest.raises(ValueError, match="Unknown metric"):
        sweep.run({"mass_ratio": [1.0]}, n_beads=30, energy_at=[10], jobs=1, metrics=["nope"])


def striker_rebound(result, point):
    """Test metric: the striker's velocity at impact (scalar column) and the beads' mean velocity (array)."""
    return {"striker_v_t0": float(result.striker_v[0]), "mean_v_trace": result.v.mean(axis=1)}


@pytest.mark.parametrize("grid", [{"mass_ratio": [1.0, 0.59, 0.24, 0.05]}, {"striker_mass_ratio": [0.17, 4.0]}])
def test_default_t_end_lets_the_pulse_cross_the_chain(grid):
    """The default record holds the leading pulse's first passage of every bead up to the last but one, and the
    force train's counting window at 3/4 of the chain (so the metrics never run out of record)."""
    from ldvkit.sweep.runner import run_task
    pts = sweep.resolve_points(grid, case="AR2", n_beads=80, energy_at=[10])
    for p in pts:
        row = run_task([p], [], p.v0, store_maps=True)[0]
        res = row["result"]
        _, t_pk, _ = M.first_passage(res)
        assert np.all(np.isfinite(t_pk[:-1])), (p, np.flatnonzero(~np.isfinite(t_pk)))
        k = 60
        V = M.pulse_speed(res)["speed_m_s"]
        x_wall = res.chain.positions[-1] + res.chain.radii[-1]
        assert t_pk[k - 1] + 1.8 * (x_wall - res.chain.positions[k - 1]) / V < res.t[-1]
        assert res.t[-1] == pytest.approx(M.default_t_end(p), abs=1.0 / p.sample_rate)
