"""ldvkit.synth: synthetic shots checked against their own truth, against sim, and through the readers."""
from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import signal
from scipy.interpolate import CubicSpline

import sim
from ldvkit import synth
from ldvkit.cli import main
from ldvkit.io import read_folder

N_BEADS = 8
PARTICLES = [1, 2, 5, 8]
LSB = 20.0 / 4096


@pytest.fixture(scope="module")
def run():
    return synth.generate("R1", repetitions=3, particles=PARTICLES, n_beads=N_BEADS, seed=11)


def _entries(run):
    return list(zip(run.shots, run.truth["shots"]))


def _mean_force(res):
    f = res.forces()
    return 0.5 * (f[0] + f[1])


# ---------------------------------------------------------------------------------------- building blocks
def test_quantize_known_levels():
    x = np.array([0.0, LSB * 0.49, LSB * 0.51, -LSB * 3.2, 9.9, 10.5, -10.5, -10.0])
    q = synth.quantize(x, bits=12, full_scale_V=10.0)
    assert q[:4].tolist() == [0.0, 0.0, LSB, -3 * LSB]
    assert q[4] == pytest.approx(2028 * LSB)
    assert q[5] == np.inf and q[6] == -np.inf
    assert q[7] == -2048 * LSB                                   # the lowest code is in range
    c = synth.quantize(x, bits=12, full_scale_V=10.0, overrange="clip")
    assert c[5] == 2047 * LSB and c[6] == -2048 * LSB
    with pytest.raises(ValueError, match="overrange"):
        synth.quantize(x, overrange="nan")


def test_decoder_delay_is_butterworth_dc_group_delay():
    # analog Butterworth of order n: tau(0) = sum_k sin((2k-1) pi / 2n) / omega_c
    cfg = synth.SynthConfig()
    n = cfg.lowpass_order
    tau = sum(math.sin((2 * k - 1) * math.pi / (2 * n)) for k in range(1, n + 1)) / (2 * math.pi * cfg.lowpass_hz)
    assert synth.decoder_delay(cfg) == pytest.approx(tau, rel=5e-3)
    assert synth.decoder_delay(synth.SynthConfig(lowpass_hz=None)) == 0.0


@pytest.mark.parametrize("kw, match", [
    ({"v0_m_s": -1.0}, "v0_m_s"), ({"v0_std_m_s": 0.5}, "v0_std_m_s"), ({"angle_deg": 90}, "angle_deg"),
    ({"adc_bits": 1}, "adc_bits"), ({"trigger_level_V": 5.0}, "trigger_level_V"),
    ({"overrange": "wrap"}, "overrange"), ({"trigger_polarity": 0}, "trigger_polarity"),
    ({"lowpass_hz": 6e6}, "lowpass_hz"), ({"scale_m_s_per_V": float("nan")}, "scale_m_s_per_V"),
])
def test_config_rejects_bad_values(kw, match):
    with pytest.raises(ValueError, match=match):
        synth.SynthConfig(**kw)


def test_generate_rejects_bad_requests():
    with pytest.raises(ValueError, match="Unknown case"):
        synth.generate("R9", seed=1)
    with pytest.raises(ValueError, match="particle 9"):
        synth.generate("R1", n_beads=8, particles=[1, 9], seed=1)
    with pytest.raises(ValueError, match="repetitions"):
        synth.generate("R1", n_beads=8, repetitions=0, seed=1)


# ---------------------------------------------------------------------------------------- the records
def test_record_layout_and_metadata(run):
    assert len(run.shots) == len(PARTICLES) * 3
    assert [(s.meta.particle, s.meta.repetition) for s in run.shots] == [(p, r) for p in PARTICLES for r in (1, 2, 3)]
    for shot, e in _entries(run):
        assert shot.n_samples == 2000
        assert shot.time[200] == 0.0 and shot.time[0] == pytest.approx(-200e-6, abs=1e-15)
        np.testing.assert_allclose(np.diff(shot.time), 1e-6, rtol=1e-9)
        assert shot.meta.striker_velocity_m_s == e["striker_velocity_m_s"]
        assert shot.meta.angle_deg == 45.0 and shot.meta.scale_m_s_per_V == 0.125
        assert shot.meta.case == "R1" and shot.meta.source.startswith("ldvkit synth")
        # values are ADC levels
        for a in (shot.ldv, shot.trigger):
            np.testing.assert_array_equal(a, np.rint(a / LSB) * LSB)
        # the true impact lies before t = 0, by the trigger delay plus less than one sample
        assert -30e-6 < e["impact_time_s"] < 0
        assert 0 <= e["clock_phase_s"] < 1e-6
        assert not shot.saturated and e["saturated"] == []
    # the clock phase really varies (sub-sample information)
    phases = [e["clock_phase_s"] for e in run.truth["shots"]]
    assert np.ptp(phases) > 0.5e-6


def test_trigger_crossing_where_truth_says(run):
    level = 0.5
    for shot, e in _entries(run):
        tr, t = shot.trigger, shot.time
        assert tr[200] >= level > tr[199]                       # the recorder triggered on sample 200
        assert np.all(tr[:199] < level)
        # linear interpolation of the recorded samples finds the noise-free crossing of the truth
        t_lin = t[199] + (level - tr[199]) / (tr[200] - tr[199]) * (t[200] - t[199])
        assert abs(t_lin - e["trigger_time_s"]) < 0.25e-6
        assert -1.3e-6 < e["trigger_time_s"] < 0.3e-6


def test_trigger_delay_and_gain_against_direct_simulation(run):
    chain = sim.paper_chain("R1", N_BEADS)
    nominal = sim.simulate(chain, 0.4e-3, striker=sim.Striker(0.94), dt=1e-7, sample_rate=1e7)
    gain = run.truth["trigger_gain_V_per_N"]
    assert gain * _mean_force(nominal).max() == pytest.approx(4.0, rel=1e-5)      # peak ~4 V at nominal v0
    for shot, e in _entries(run)[:3]:
        res = sim.simulate(chain, 0.1e-3, striker=sim.Striker(e["striker_velocity_m_s"]), dt=1e-7, sample_rate=1e7)
        v = gain * _mean_force(res)
        i = int(np.argmax(v >= 0.5))
        t_c = res.t[i - 1] + (0.5 - v[i - 1]) / (v[i] - v[i - 1]) * (res.t[i] - res.t[i - 1])
        # time from impact to the level crossing, as sim sees it
        assert e["trigger_time_s"] - e["impact_time_s"] == pytest.approx(t_c, abs=3e-9)


def test_noise_std_matches_configuration(run):
    ldv_norm, trig = [], []
    for shot, e in _entries(run):
        before = shot.time < e["impact_time_s"] - 1e-6            # chain at rest: noise only
        assert before.sum() > 150
        ldv_norm.append(shot.ldv[before] / e["ldv_noise_V"])
        trig.append(shot.trigger[before])
        assert e["ldv_noise_V"] == pytest.approx(0.003 * e["peak_velocity_m_s"] * math.cos(math.pi / 4) / 0.125,
                                                 rel=1e-6)
    x = np.concatenate(ldv_norm)
    sig = np.mean([e["ldv_noise_V"] for e in run.truth["shots"]])
    expect = math.sqrt(1 + (LSB / sig) ** 2 / 12)                 # Sheppard: noise + quantization
    assert abs(x.mean()) < 4 / math.sqrt(x.size) * expect
    assert x.std() == pytest.approx(expect, rel=0.06)
    y = np.concatenate(trig)
    expect = math.sqrt(0.005 ** 2 + LSB ** 2 / 12)
    assert y.std() == pytest.approx(expect, rel=0.06)


@pytest.fixture(scope="module")
def run_other():
    cfg = synth.SynthConfig(angle_deg=30.0, scale_m_s_per_V=0.2, lowpass_hz=100e3, ldv_noise=0.01, lowpass_order=2)
    return synth.generate("AR2", repetitions=2, particles=[1, 6], n_beads=6, seed=12, config=cfg)


def _expected_ldv(run, shot, e):
    """Truth -> the LDV voltage a noise-free decoder gives on this shot's samples (independent rebuild)."""
    c = run.truth["clean"]
    cfg = run.truth["config"]
    t_nom = np.asarray(c["t_s"])
    row = np.asarray(c["velocity_m_s"][c["particles"].index(shot.meta.particle)])
    s = e["striker_velocity_m_s"] / c["v0_m_s"]
    spl = CubicSpline(t_nom, row)
    fs_fine = 10e6
    tau = shot.time[0] - e["impact_time_s"] + np.arange(shot.n_samples * 10) / fs_fine     # true time
    x = tau * s ** 0.2
    v = np.where(x > 0, s * spl(np.clip(x, 0, t_nom[-1])), 0.0)
    sos = signal.butter(cfg["lowpass_order"], cfg["lowpass_hz"], fs=fs_fine, output="sos")
    volts = signal.sosfilt(sos, v * math.cos(math.radians(cfg["angle_deg"])) / cfg["scale_m_s_per_V"])
    return volts[::10]


@pytest.mark.parametrize("which", ["run", "run_other"])
def test_ldv_is_lowpassed_clean_velocity_within_noise(which, request):
    run = request.getfixturevalue(which)
    for shot, e in _entries(run):
        exp = _expected_ldv(run, shot, e)
        resid = shot.ldv - exp
        sig = math.sqrt(e["ldv_noise_V"] ** 2 + LSB ** 2 / 12)
        assert np.abs(exp).max() > 30 * sig                     # a real signal is compared
        assert resid.std() == pytest.approx(sig, rel=0.1)
        assert abs(resid.mean()) < 5 * sig / math.sqrt(resid.size)
        assert np.abs(resid).max() < 5.5 * sig
    # and without the low-pass the match is clearly worse on the steep leading edge of bead 1
    shot, e = _entries(run)[0]
    c = run.truth["clean"]
    s = e["striker_velocity_m_s"] / c["v0_m_s"]
    raw = s * np.interp((shot.time - e["impact_time_s"]) * s ** 0.2, c["t_s"], c["velocity_m_s"][0], left=0)
    cfg = run.truth["config"]
    raw_V = raw * math.cos(math.radians(cfg["angle_deg"])) / cfg["scale_m_s_per_V"]
    assert np.abs(shot.ldv - raw_V).max() > 2 * np.abs(shot.ldv - _expected_ldv(run, shot, e)).max()


def test_striker_velocity_statistics():
    cfg = synth.SynthConfig(v0_m_s=0.94, v0_std_m_s=0.017)
    r = synth.generate("AR1", n_beads=3, particles=[1], repetitions=400, seed=2024, config=cfg)
    v = np.array([s.meta.striker_velocity_m_s for s in r.shots])
    n = v.size
    assert abs(v.mean() - 0.94) < 5 * 0.017 / math.sqrt(n)
    assert abs(v.std(ddof=1) - 0.017) < 5 * 0.017 / math.sqrt(2 * (n - 1))
    np.testing.assert_allclose(v, np.round(v, 6), rtol=0, atol=1e-12)   # velocity gate resolution 1 um/s
    assert len(set(v.tolist())) > 0.9 * n


def test_hertz_rescaling_path_equals_direct_simulation():
    quiet = dict(ldv_noise=0.0, trigger_noise_V=0.0)
    kw = dict(n_beads=N_BEADS, particles=[1, 4, 8], repetitions=2, seed=5)
    a = synth.generate("R2", config=synth.SynthConfig(**quiet), **kw)
    b = synth.generate("R2", config=synth.SynthConfig(hertz_rescale=False, **quiet), **kw)
    for sa, sb, ea, eb in zip(a.shots, b.shots, a.truth["shots"], b.truth["shots"]):
        assert ea["striker_velocity_m_s"] == eb["striker_velocity_m_s"] != 0.94
        assert ea["impact_time_s"] == pytest.approx(eb["impact_time_s"], abs=2e-12)
        assert ea["trigger_time_s"] == pytest.approx(eb["trigger_time_s"], abs=2e-12)
        lead = sa.time < 0.4e-3                                    # leading pulse (before wall echoes mix)
        assert np.abs(sa.ldv - sb.ldv)[lead].max() <= LSB * 1.0001
        assert np.abs(sa.trigger - sb.trigger)[lead].max() <= LSB * 1.0001
    # the identity itself: truth's nominal block rescaled equals a simulation at that v0
    c = a.truth["clean"]
    v0 = 0.97
    res = sim.simulate(sim.paper_chain("R2", N_BEADS), 0.4e-3, striker=sim.Striker(v0), dt=1e-7, sample_rate=1e6)
    resc = synth.rescaled_velocity(c["t_s"], c["velocity_m_s"], c["v0_m_s"], v0)[:, :300]
    direct = res.v[[p - 1 for p in c["particles"]], :300]
    # linear interpolation of a 1 MHz grid: agreement to ~1e-3 of v0 on the leading pulse
    assert np.abs(resc - direct).max() < 2e-3 * v0


def test_damping_lowers_the_far_pulse():
    kw = dict(n_beads=N_BEADS, particles=[8], repetitions=1, seed=3)
    free = synth.generate("AR1", **kw)
    damped = synth.generate("AR1", config=synth.SynthConfig(damping=5.0), **kw)
    assert damped.truth["shots"][0]["peak_velocity_m_s"] < 0.97 * free.truth["shots"][0]["peak_velocity_m_s"]
    assert damped.truth["config"]["damping"] == 5.0
    assert damped.experiment.extra["synth"]["damping"] == 5.0


def test_saturation_is_visible(tmp_path):
    cfg = synth.SynthConfig(scale_m_s_per_V=0.03)                 # bead 1 gives ~ 20 V > 10 V full scale
    r = synth.generate("R1", n_beads=4, particles=[1, 4], repetitions=1, seed=1, config=cfg)
    s1 = r.shots[0]
    assert s1.saturated and s1.saturated_channels() == ["ldv"] and r.truth["shots"][0]["saturated"] == ["ldv"]
    assert np.isposinf(s1.ldv).any() and np.isfinite(s1.trigger).all()
    for fmt in ("native", "keysight"):
        back = read_folder(synth.write_folder(r, tmp_path / fmt, format=fmt))
        assert back.shots[0].saturated and np.isposinf(back.shots[0].ldv).sum() == np.isposinf(s1.ldv).sum()
    rail = synth.generate("R1", n_beads=4, particles=[1], repetitions=1, seed=1,
                          config=synth.SynthConfig(scale_m_s_per_V=0.03, overrange="clip"))
    assert not rail.shots[0].saturated and rail.shots[0].ldv.max() == 2047 * LSB


# ---------------------------------------------------------------------------------------- folders
def _files(folder: Path):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("fmt, gz", [("native", True), ("native", False), ("keysight", False),
                                     ("tektronix", True), ("picoscope", False)])
def test_folder_round_trip(run, tmp_path, fmt, gz):
    folder = synth.write_folder(run, tmp_path / "shots", format=fmt, gzip=gz)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                           # headers agree with experiment.toml
        back = read_folder(folder)
    assert back.errors == [] and back.ignored_files == [synth.TRUTH_FILE]
    assert len(back) == len(run.shots)
    truth = json.loads((folder / synth.TRUTH_FILE).read_text())
    assert truth["ldvkit_synth_truth"] == 1 and truth["config"]["format"] == fmt
    exp, exp0 = back.experiment, run.experiment
    assert exp.chain.diameters_mm == exp0.chain.diameters_mm and exp.chain.wall
    assert exp.chain.material == "chrome_steel"
    assert (exp.striker.diameter_mm, exp.striker.velocity_m_s) == (19.05, 0.94)
    assert (exp.ldv.angle_deg, exp.ldv.scale_m_s_per_V) == (45.0, 0.125)
    assert exp.ldv.delay_s == pytest.approx(synth.decoder_delay(run.config), rel=1e-5)
    assert exp.trigger.polarity == 1 and exp.extra["synth"]["seed"] == "11"
    by_file = {e["file"]: e for e in truth["shots"]}
    for orig, got in zip(run.shots, sorted(back, key=lambda s: (s.meta.particle, s.meta.repetition))):
        e = by_file[got.meta.source]
        assert (got.meta.particle, got.meta.repetition) == (orig.meta.particle, orig.meta.repetition)
        assert (e["particle"], e["repetition"]) == (orig.meta.particle, orig.meta.repetition)
        assert got.meta.striker_velocity_m_s == orig.meta.striker_velocity_m_s == e["striker_velocity_m_s"]
        assert (got.meta.angle_deg, got.meta.scale_m_s_per_V) == (45.0, 0.125)
        assert got.meta.source.endswith(".csv.gz" if gz else ".csv")
        if fmt == "picoscope":                                   # time written in ms
            np.testing.assert_allclose(got.time, orig.time, rtol=0, atol=1e-18)
        else:
            np.testing.assert_array_equal(got.time, orig.time)
        if fmt == "native":                                      # written compactly: every ADC code kept
            np.testing.assert_array_equal(np.rint(got.ldv / LSB), np.rint(orig.ldv / LSB))
            np.testing.assert_array_equal(np.rint(got.trigger / LSB), np.rint(orig.trigger / LSB))
            assert got.meta.case == "R1" and got.meta.header["source"].startswith("ldvkit synth")
        else:
            np.testing.assert_array_equal(got.ldv, orig.ldv)
            np.testing.assert_array_equal(got.trigger, orig.trigger)


def test_native_exact_digits_round_trip(run, tmp_path):
    back = read_folder(synth.write_folder(run, tmp_path / "x", digits=None))
    for orig, got in zip(run.shots, back):
        np.testing.assert_array_equal(got.ldv, orig.ldv)
        np.testing.assert_array_equal(got.trigger, orig.trigger)


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    kw = dict(n_beads=6, particles=[1, 6], repetitions=2, gzip=True)
    a = _files(synth.make_folder("AR2", tmp_path / "a", seed=42, **kw))
    b = _files(synth.make_folder("AR2", tmp_path / "b", seed=42, **kw))
    c = _files(synth.make_folder("AR2", tmp_path / "c", seed=43, **kw))
    assert a == b
    assert set(a) == set(c)
    shots = [k for k in a if k.endswith(".csv.gz")]
    assert len(shots) == 4 and all(a[k] != c[k] for k in shots)
    assert a["truth.json"] != c["truth.json"]


def test_folder_is_not_overwritten_silently(run, tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not empty"):
        synth.write_folder(run, target)
    with pytest.raises(ValueError, match="not a folder written by ldvkit synth"):
        synth.write_folder(run, target, force=True)
    assert (target / "notes.txt").read_text() == "mine"

    mine = tmp_path / "synth"
    synth.write_folder(run, mine, format="keysight")
    synth.write_folder(run, mine, format="native", gzip=True, force=True)      # a synth folder is replaced
    assert json.loads((mine / "truth.json").read_text())["config"]["format"] == "native"
    assert [p.name for p in mine.glob("*.csv")] == ["shots.csv"]
    assert len(list(mine.glob("p*.csv.gz"))) == len(run.shots)
    (mine / "user.txt").write_text("keep")
    with pytest.raises(ValueError, match="not a folder written by ldvkit synth"):
        synth.write_folder(run, mine, force=True)
    assert (mine / "user.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "synth"]     # no temporary leftovers


def test_cli_writes_a_readable_folder(tmp_path, capsys):
    out = tmp_path / "cli"
    rc = main(["synth", "--case", "AR2", "--beads", "6", "--particles", "1-2,6", "--repetitions", "2",
               "--seed", "9", "--v0", "0.9", "--v0-std", "0.01", "--noise", "0.005", "--format", "tektronix",
               "-o", str(out), "-q"])
    assert rc == 0
    back = read_folder(out)
    assert back.particles == [1, 2, 6] and back.repetitions == [1, 2]
    assert back.experiment.striker.velocity_m_s == 0.9 and back.experiment.ldv.channel == "CH1"
    truth = json.loads((out / "truth.json").read_text())
    assert truth["seed"] == 9 and truth["config"]["ldv_noise"] == 0.005
    rc = main(["synth", "--case", "AR2", "--beads", "6", "-o", str(out), "-q"])
    assert rc == 1 and "not empty" in capsys.readouterr().err


def test_seed_none_records_entropy_that_reproduces_the_run():
    kw = dict(n_beads=4, particles=[2], repetitions=2)
    a = synth.generate("R1", seed=None, **kw)
    b = synth.generate("R1", seed=a.truth["seed"], **kw)
    assert isinstance(a.truth["seed"], int) and a.truth["seed"] > 2 ** 32
    for sa, sb in zip(a.shots, b.shots):
        np.testing.assert_array_equal(sa.ldv, sb.ldv)
        np.testing.assert_array_equal(sa.trigger, sb.trigger)


def test_custom_chain_with_sensor_bead_mass(tmp_path):
    base = sim.paper_chain("AR2", 5)
    masses = np.array(base.masses)
    masses[0] *= 1.05                                            # the embedded piezo makes bead 1 heavier
    chain = sim.Chain(base.radii, wall_right=True, masses=masses)
    r = synth.generate(chain, particles=[1], repetitions=1, seed=4)
    assert r.experiment.chain.sensor_mass_g == pytest.approx(masses[0] * 1e3, rel=1e-12)
    back = read_folder(synth.write_folder(r, tmp_path / "c"))
    assert back.experiment.chain.to_sim() == r.experiment.chain.to_sim()      # the chain synth simulated
    np.testing.assert_allclose(back.experiment.chain.to_sim().masses, chain.masses, rtol=1e-14)
    assert r.truth["case"] is None and back.shots[0].meta.case is None
    with pytest.raises(ValueError, match="bead 3"):
        masses[2] *= 2
        synth.generate(sim.Chain(base.radii, masses=masses), particles=[1], repetitions=1, seed=4)

