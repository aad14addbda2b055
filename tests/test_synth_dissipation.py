"""Dissipative synthetic experiments: shots at their own v0 under a contact law, several velocity groups in one
folder, per-bead diameter scatter, the extended truth.json, and `ldvkit report` on such a folder."""
from __future__ import annotations

import json

import numpy as np
import pytest

import sim
from ldvkit import synth
from ldvkit.cli import main

KK = sim.Dissipation("kuwabara-kono", A=1.05e-7)
OLD_TRUTH_KEYS = {"ldvkit_synth_truth", "ldvkit_version", "numpy_version", "scipy_version", "case", "seed", "config",
                  "trigger_gain_V_per_N", "ldv_delay_s", "adc_lsb_V", "nominal_energy_error", "shots", "clean"}
OLD_SHOT_KEYS = {"file", "particle", "repetition", "striker_velocity_m_s", "impact_time_s", "trigger_time_s",
                 "clock_phase_s", "ldv_noise_V", "trigger_noise_V", "peak_velocity_m_s", "saturated"}


def test_without_the_new_options_nothing_changes():
    """No new key in truth.json or experiment.toml, and one explicit group at v0 gives the same shots."""
    cfg = synth.SynthConfig()
    assert not cfg.extended and set(cfg.as_dict()) == {f for f in cfg.__dataclass_fields__} - {
        "dissipation", "v0_groups_m_s", "diameter_tol_mm"}
    run = synth.generate("AR1", n_beads=6, particles=[1, 4], repetitions=2, seed=11)
    assert set(run.truth) == OLD_TRUTH_KEYS and all(set(e) == OLD_SHOT_KEYS for e in run.truth["shots"])
    assert "dissipation" not in run.experiment.to_toml() and "diameter_tol" not in run.experiment.to_toml()
    one = synth.generate("AR1", n_beads=6, particles=[1, 4], repetitions=2, seed=11,
                         config=synth.SynthConfig(v0_groups_m_s=(0.94,)))
    for a, b in zip(run.shots, one.shots):
        np.testing.assert_array_equal(a.ldv, b.ldv)
        np.testing.assert_array_equal(a.trigger, b.trigger)
        assert a.meta.striker_velocity_m_s == b.meta.striker_velocity_m_s


def test_groups_each_shot_at_its_own_v0_under_the_law():
    """Three velocity groups; with Kuwabara-Kono the far peak / v0 falls as v0 rises (a lossless chain is
    self-similar: the same at every v0), so no shot was Hertz-rescaled."""
    groups = (0.47, 0.94, 1.88)
    kw = dict(n_beads=24, particles=[2, 20], repetitions=2, seed=3)
    lossy = synth.generate("AR1", config=synth.SynthConfig(dissipation=KK, v0_groups_m_s=groups, v0_std_m_s=0.0),
                           **kw)
    free = synth.generate("AR1", config=synth.SynthConfig(v0_groups_m_s=groups, v0_std_m_s=0.0), **kw)
    shots = lossy.truth["shots"]
    assert len(shots) == 2 * 3 * 2
    assert [e["repetition"] for e in shots if e["particle"] == 20] == [1, 2, 3, 4, 5, 6]
    assert [e["v0_group"] for e in shots if e["particle"] == 20] == [0, 0, 1, 1, 2, 2]
    assert all(e["striker_velocity_m_s"] == e["v0_nominal_m_s"] == groups[e["v0_group"]] for e in shots)
    assert [s.meta.striker_velocity_m_s for s in lossy.shots] == [e["striker_velocity_m_s"] for e in shots]

    def far(run):
        return np.array([e["peak_velocity_m_s"] / e["striker_velocity_m_s"] for e in run.truth["shots"]
                         if e["particle"] == 20 and e["repetition"] % 2])

    np.testing.assert_allclose(far(free), far(free)[0], rtol=2e-3)        # self-similar
    lf = far(lossy)
    assert lf[0] > lf[1] > lf[2] and lf[0] < far(free)[0]
    assert not any(e["saturated"] for e in shots)          # the trigger gain is set on the fastest group
    le = lossy.truth["leading_pulse_energy"]
    assert [g["v0_m_s"] for g in le["groups"]] == list(groups) and le["t_s"] is None   # particles not consecutive


def test_scattered_diameters_are_fixed_per_bead_and_seeded():
    cfg = synth.SynthConfig(diameter_tol_mm=0.0025, dissipation="dashpot:c=4.449")
    a = synth.generate("R1", n_beads=8, particles=[3], repetitions=2, seed=5, config=cfg)
    b = synth.generate("R1", n_beads=8, particles=[3], repetitions=2, seed=5, config=cfg)
    c = synth.generate("R1", n_beads=8, particles=[3], repetitions=2, seed=6, config=cfg)
    nom = np.array(a.truth["nominal_diameters_mm"])
    act = np.array(a.truth["diameters_mm"])
    assert list(nom) == a.experiment.chain.diameters_mm          # experiment.toml: the nominal chain
    assert np.all(np.abs(act - nom) <= 0.0025) and np.all(act != nom)
    assert act.tolist() == b.truth["diameters_mm"] and act.tolist() != c.truth["diameters_mm"]
    np.testing.assert_array_equal(a.shots[0].ldv, b.shots[0].ldv)
    assert a.truth["dissipation"] == {"law": "dashpot", "parameters": {"c": 4.449}, "units": {"c": "N s/m"},
                                      "spec": "dashpot:c=4.449"}
    assert a.truth["config"]["dissipation"] == "dashpot:c=4.449" and a.truth["config"]["diameter_tol_mm"] == 0.0025
    toml = a.experiment.to_toml()
    assert 'dissipation = "dashpot:c=4.449"' in toml and "diameter_tol_mm = 0.0025" in toml


def test_truth_energies_lossless_above_dissipative():
    cfg = synth.SynthConfig(dissipation=sim.Dissipation("hysteretic", eps=0.9801, drag_tau=0.05), v0_std_m_s=0.0,
                            post_trigger_s=0.8e-3)
    run = synth.generate("R1", n_beads=16, repetitions=1, seed=2, config=cfg)
    le = run.truth["leading_pulse_energy"]
    assert le["n_particles"] == 9 and le["particles"] == [1, 16]
    g = le["groups"][0]
    lossless = np.array(g["lossless"], dtype=float)
    lossy = np.array(g["dissipative"], dtype=float)
    ok = np.isfinite(lossless) & np.isfinite(lossy) & (np.array(le["t_s"]) > 0.1e-3)
    assert ok.sum() > 100 and np.all(lossy[ok] < lossless[ok])
    assert 0.05 < g["dissipated_fraction_at_end"] < 0.5 and g["energy_error"] < 2e-8
    assert run.truth["nominal_energy_error"] < 2e-8        # the ledger of the nominal dissipative run


@pytest.mark.parametrize("kw, match", [
    (dict(dissipation="viscous:c=1"), "Unknown dissipation law"),
    (dict(dissipation=3.0), "expected a sim.Dissipation"),
    (dict(dissipation=KK, damping=1.0), "damping .* or dissipation, not both"),
    (dict(dissipation=KK, sim_method="rkn4"), "needs sim_method='rk4'"),
    (dict(v0_groups_m_s=(0.5, -1.0)), "expected one or more finite velocities > 0"),
    (dict(v0_groups_m_s=(0.5, 0.5)), "a velocity repeats"),
    (dict(v0_groups_m_s=(0.05, 0.5)), "too large for the group at 0.05"),
    (dict(diameter_tol_mm=-0.01), "diameter_tol_mm = -0.01: expected >= 0"),
])
def test_bad_config(kw, match):
    with pytest.raises(ValueError, match=match):
        synth.SynthConfig(**kw)


def test_cli_options(tmp_path, capsys):
    out = tmp_path / "f"
    rc = main(["synth", "--case", "AR1", "--beads", "6", "--particles", "2", "--repetitions", "1", "--seed", "1",
               "--v0", "0.47,0.94", "--dissipation", "hunt-crossley:alpha=0.01", "--drag-tau", "0.1",
               "--diameter-tol-mm", "0.002", "-o", str(out)])
    assert rc == 0
    assert "2 v0 groups" in capsys.readouterr().out
    truth = json.loads((out / "truth.json").read_text())
    assert truth["dissipation"]["spec"] == "hunt-crossley:alpha=0.01,drag_tau=0.1"
    assert truth["v0_groups_m_s"] == [0.47, 0.94] and truth["config"]["v0_m_s"] == 0.47
    rows = (out / "shots.csv").read_text().splitlines()[1:]
    assert [float(r.split(",")[3]) for r in rows] == [e["striker_velocity_m_s"] for e in truth["shots"]]
    rc = main(["synth", "--case", "AR1", "--beads", "6", "--dissipation", "dashpot:k=1", "-o", str(tmp_path / "g")])
    assert rc == 2 and "unknown coefficient k" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["synth", "--case", "AR1", "--v0", "0.5,x", "-o", str(tmp_path / "h")])


@pytest.mark.slow
def test_report_on_a_dissipative_folder(tmp_path):
    """`ldvkit report` runs on a Kuwabara-Kono folder, and the measured leading-pulse energy sits below the
    lossless model (the report's own simulation, which is truth.json's lossless curve) by what truth.json says."""
    folder = tmp_path / "kk"
    assert main(["synth", "--case", "R1", "--beads", "16", "--repetitions", "2", "--seed", "1", "--v0-std", "0",
                 "--dissipation", "kuwabara-kono:A=1.05e-7", "-o", str(folder), "-q"]) == 0
    assert main(["report", str(folder), "-o", str(tmp_path / "out"), "-q"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    truth = json.loads((folder / "truth.json").read_text())
    le = truth["leading_pulse_energy"]
    t = np.array(le["t_s"])
    lossless = np.array(le["groups"][0]["lossless"], dtype=float)
    lossy = np.array(le["groups"][0]["dissipative"], dtype=float)
    at = np.array([0.1e-3, 0.15e-3, 0.2e-3, 0.25e-3])      # while the 9-particle window is inside the chain
    meas = np.interp(at, summary["energy"]["t_s"], np.array(summary["energy"]["mean"], dtype=float))
    model = np.interp(at, summary["simulation"]["energy"]["t_s"],
                      np.array(summary["simulation"]["energy"]["value"], dtype=float))
    np.testing.assert_allclose(model, np.interp(at, t, lossless), atol=2e-3)
    drop = np.interp(at, t, lossless) - np.interp(at, t, lossy)
    assert np.all(drop > 0.015)
    np.testing.assert_allclose(model - meas, drop, atol=0.01)
