"""ldvkit.align: impact moment, band-limited shifting, velocity conversion, quality control."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.ndimage import fourier_shift

from ldvkit import align, synth
from ldvkit.shot import Shot, ShotSet

DT = 1e-6


def _two_body_hertz(T=70e-6):
    """Exact Hertz impact of two free spheres: F/F_max(tau) from delta'' = -k delta^{3/2} (known answer).

    Nondimensional: v0 = 1, maximum compression 1, so k = 5/4; the contact lasts 2.943 (in units
    delta_m / v0), scaled here to `T`.
    """
    from scipy.integrate import solve_ivp
    k = 1.25
    sol = solve_ivp(lambda _, y: [y[1], -k * max(y[0], 0.0) ** 1.5], (0.0, 2.95), [0.0, 1.0], method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    scale = 2.9432 / T

    def force(tau):
        tau = np.asarray(tau, dtype=float)
        x = np.clip(tau * scale, 0.0, 2.9432)
        d = np.clip(sol.sol(x)[0], 0.0, None)
        return np.where(tau > 0, d ** 1.5, 0.0)
    return force


_FORCE = _two_body_hertz()


def hertz_pulse(t, t0, amp=4.0):
    """A Hertz contact pulse (two-body impact, 70 us long) of peak `amp`, first contact at t0."""
    return amp * _FORCE(t - t0)


def make_shot(t0=0.37e-6, *, n_pre=200, n=2000, noise=0.0, polarity=1, dtype=np.float64, seed=0, ldv=None):
    rng = np.random.default_rng(seed)
    t = (np.arange(n) - n_pre) * DT
    trig = polarity * hertz_pulse(t, t0) + noise * rng.standard_normal(n)
    v = np.zeros(n) if ldv is None else ldv(t)
    return Shot(t, {"ldv": v.astype(dtype), "trigger": trig.astype(dtype)},
                meta={"trigger_channel": "trigger", "ldv_channel": "ldv", "particle": 1, "repetition": 1,
                      "angle_deg": 45.0, "scale_m_s_per_V": 0.125, "striker_velocity_m_s": 0.94, "source": "a.csv"})


# ---- impact moment on hand-made signals -----------------------------------------------------------
@pytest.mark.parametrize("frac", [0.0, 0.13, 0.5, 0.91])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_hertz_onset_recovers_subsample_impact(frac, dtype):
    t0 = (-5 + frac) * DT
    est = align.find_impact(make_shot(t0, dtype=dtype))
    assert est.ok and est.method == "hertz" and est.reason is None
    assert abs(est.time_s - t0) / DT < 0.02
    # the threshold crossing (10 % of the peak) lags the impact by several samples
    assert est.impact_offset_samples > 3


def test_threshold_method_is_the_interpolated_crossing():
    shot = make_shot(0.2e-6)
    est = align.find_impact(shot, method="threshold", threshold=0.5)
    t = shot.time
    y = shot.trigger
    k = int(np.argmax(y >= 0.5))
    expect = t[k - 1] + (0.5 - y[k - 1]) / (y[k] - y[k - 1]) * DT
    assert est.ok and est.time_s == pytest.approx(expect, abs=1e-15)
    assert est.threshold_time_s == est.time_s


def test_negative_polarity():
    t0 = 1.6e-6
    est = align.find_impact(make_shot(t0, polarity=-1), polarity=-1)
    assert est.ok and abs(est.time_s - t0) / DT < 0.02
    bad = align.find_impact(make_shot(t0, polarity=-1), polarity=1)
    assert not bad.ok and "no impact found" in bad.reason


def test_noise_only_is_no_impact():
    shot = make_shot()
    shot.channels["trigger"] = np.random.default_rng(1).normal(0, 5e-3, shot.n_samples)
    est = align.find_impact(shot)
    assert not est.ok and est.time_s is None and est.reason.startswith("no impact found")


def test_trigger_at_record_start_is_an_edge():
    est = align.find_impact(make_shot(0.4e-6, n_pre=6, noise=5e-3))
    assert not est.ok and "edge" in est.reason


def test_bad_options():
    with pytest.raises(ValueError, match="Unknown method"):
        align.find_impact(make_shot(), method="peak")
    with pytest.raises(ValueError, match="polarity"):
        align.find_impact(make_shot(), polarity=2)


# ---- band-limited interpolation and cross-correlation ------------------------------------------------
def _bandlimited(n, rng, fmax=0.4):
    """A periodic signal with components up to fmax * fs (exactly shiftable with fourier_shift)."""
    spec = np.zeros(n // 2 + 1, complex)
    kmax = int(fmax * n)
    spec[1:kmax] = rng.normal(size=kmax - 1) + 1j * rng.normal(size=kmax - 1)
    return np.fft.irfft(spec, n)


@pytest.mark.parametrize("shift", [0.0, 0.25, 0.5, 0.77, 3.4])
def test_resample_matches_fourier_shift(shift):
    rng = np.random.default_rng(2)
    y = _bandlimited(1024, rng)
    truth = np.fft.ifft(fourier_shift(np.fft.fft(y), -shift)).real     # y(k + shift)
    out = align.resample(y, 0.0, DT, (np.arange(1024) + shift) * DT)
    core = slice(64, 900)
    assert np.max(np.abs(out[core] - truth[core])) < 1e-4 * np.max(np.abs(y))


def test_resample_time_scaled_and_outside():
    rng = np.random.default_rng(3)
    n = 1024
    spec = np.zeros(n // 2 + 1, complex)
    spec[1:300] = rng.normal(size=299) + 1j * rng.normal(size=299)
    k = np.arange(n // 2 + 1)

    def exact(x):   # the periodic band-limited signal at real-valued sample positions x
        return (np.real(np.exp(2j * np.pi * np.outer(x, k) / n) @ (spec * np.where((k == 0) | (k == n // 2), 1, 2)))
                / n)
    y = exact(np.arange(n))
    x = 100.3 + np.arange(700) * 1.0043          # a Hertz time rescaling
    out = align.resample(y, 0.0, DT, x * DT)
    assert np.max(np.abs(out - exact(x))) < 1e-4 * np.max(np.abs(y))
    assert np.isnan(align.resample(y, 0.0, DT, [-1e-6, n * DT])).all()
    assert align.resample(y.astype(np.float32), 0.0, DT, x * DT).dtype == np.float32


def test_xcorr_lag_recovers_fourier_shift():
    a = np.exp(-0.5 * ((np.arange(512) - 200) / 5.0) ** 2) * np.sin(np.arange(512) / 3.0)
    for lag in (-3.3, -0.41, 0.0, 0.17, 2.5):
        b = np.fft.ifft(fourier_shift(np.fft.fft(a), lag)).real
        assert align.xcorr_lag(a, b) == pytest.approx(lag, abs=0.01)
        assert align.xcorr_lag(a, b, upsample=1) == pytest.approx(lag, abs=0.15)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_xcorr_lag_of_itself_is_zero(seed):
    a = np.random.default_rng(seed).normal(size=128)
    assert abs(align.xcorr_lag(a, a)) < 1e-9


# ---- conversion ----------------------------------------------------------------------------------
def test_to_velocity_scale_and_cosine_logged():
    shot = make_shot(ldv=lambda t: np.where(t > 0, 1.0, 0.0))
    align.to_velocity(shot, scale_m_s_per_V=0.125, angle_deg=60.0)
    assert shot.units["ldv"] == "m/s"
    assert shot.ldv.max() == pytest.approx(0.125 / math.cos(math.radians(60)))
    assert any("decoder scale" in m for m in shot.meta.processing)
    assert any("cos(60 deg)" in m for m in shot.meta.processing)
    again = make_shot(ldv=lambda t: np.ones_like(t))
    again.units["ldv"] = "m/s"
    align.to_velocity(again, angle_deg=0.0)
    assert np.allclose(again.ldv, 1.0)
    bad = make_shot()
    bad.units["ldv"] = "A"
    with pytest.raises(ValueError, match="unit 'A'"):
        align.to_velocity(bad)


def test_align_shot_puts_impact_at_zero_and_removes_delay():
    t0, delay = -4.63e-6, 2.1e-6
    pulse = lambda t: np.exp(-0.5 * ((t - t0 - delay - 30e-6) / 6e-6) ** 2)     # noqa: E731
    shot = make_shot(t0, ldv=pulse)
    shot.units["ldv"] = "m/s"
    grid = np.arange(-50, 200) * DT
    align.align_shot(shot, t0, grid, delay_s=delay)
    assert np.array_equal(shot.time, grid)
    assert np.max(np.abs(shot.ldv - np.exp(-0.5 * ((grid - 30e-6) / 6e-6) ** 2))) < 1e-4
    assert "decoder delay" in shot.meta.processing[-1]


# ---- acceptance against synthetic truth ------------------------------------------------------------
def _impact_errors(run, method):
    truth = {(s["particle"], s["repetition"]): s["impact_time_s"] for s in run.truth["shots"]}
    dt = run.shots[0].sample_interval
    out = []
    for s in run.shots:
        est = align.find_impact(s, method=method, polarity=run.experiment.trigger.polarity)
        assert est.ok, est.reason
        out.append((est.time_s - truth[(s.meta.particle, s.meta.repetition)]) / dt)
    return np.asarray(out)


@pytest.fixture(scope="module")
def r1_run():
    return synth.generate("R1", repetitions=40, particles=[1, 12], seed=11)


def test_impact_error_synthetic_default_noise(r1_run, capsys):
    e_h = _impact_errors(r1_run, "hertz")
    e_t = _impact_errors(r1_run, "threshold")
    rms_h, rms_t = float(np.sqrt(np.mean(e_h ** 2))), float(np.sqrt(np.mean(e_t ** 2)))
    with capsys.disabled():
        print(f"\n[align] default noise, {e_h.size} shots: hertz RMS {rms_h:.3f} samples (bias {e_h.mean():+.3f}); "
              f"threshold RMS {rms_t:.3f} samples (bias {e_t.mean():+.3f}, std {e_t.std():.3f})")
    assert rms_h < 0.2
    assert rms_t > 10 * rms_h      # the crossing lags the impact by several samples


def test_impact_error_synthetic_5x_noise(capsys):
    cfg = synth.SynthConfig(trigger_noise_V=5 * 5e-3)
    run = synth.generate("R1", repetitions=40, particles=[1], config=cfg, seed=12)
    e_h = _impact_errors(run, "hertz")
    e_t = _impact_errors(run, "threshold")
    rms_h, rms_t = float(np.sqrt(np.mean(e_h ** 2))), float(np.sqrt(np.mean(e_t ** 2)))
    with capsys.disabled():
        print(f"\n[align] 5x trigger noise (25 mV), {e_h.size} shots: hertz RMS {rms_h:.3f} samples; "
              f"threshold RMS {rms_t:.3f} samples (std {e_t.std():.3f})")
    assert rms_h < 0.5
    assert rms_t > 3 * rms_h


@pytest.mark.parametrize("case", ["AR1", "R2"])
def test_impact_other_chains(case):
    run = synth.generate(case, repetitions=10, particles=[1], seed=5)
    e = _impact_errors(run, "hertz")
    assert np.sqrt(np.mean(e ** 2)) < 0.2


# ---- process: records and quality control --------------------------------------------------------
@pytest.fixture(scope="module")
def small_run():
    return synth.generate("R1", repetitions=4, particles=[1, 2, 3, 4, 5], seed=21)


KEYS = {"file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s"}


def test_process_all_ok(small_run):
    P = align.process(small_run.shots)
    assert len(P.shots) == len(small_run.shots) == len(P.records)
    assert all(KEYS <= set(r) for r in P.records)
    assert all(r["status"] == "ok" and r["reason"] is None for r in P.records)
    assert P.missing == {}
    # the default window is the span every record covers (issue 9), at the recorder's sample interval
    spans = [(s.time[0] - r["impact_time_s"], s.time[-1] - r["impact_time_s"]) for s, r in
             zip(small_run.shots, P.records)]
    dt = small_run.shots[0].sample_interval
    assert P.window.rule == "records" and "every ok shot's record covers" in P.window.note
    assert max(a for a, _ in spans) - dt <= P.t[0] <= max(a for a, _ in spans) + dt
    assert min(b for _, b in spans) * 0.99 <= P.t[-1] <= min(b for _, b in spans) + 1e-9
    assert P.t[-1] > 1.5e-3 and P.t[1] - P.t[0] == pytest.approx(dt)
    fixed = align.process(small_run.shots, t_window=(-0.1e-3, 1.5e-3))
    assert fixed.t[0] == pytest.approx(-0.1e-3) and fixed.t[-1] == pytest.approx(1.5e-3)
    assert fixed.window.rule == "explicit"
    assert np.any(P.t == 0.0)
    truth = {(s["particle"], s["repetition"]): s["impact_time_s"] for s in small_run.truth["shots"]}
    for r in P.records:
        assert abs(r["impact_time_s"] - truth[(r["particle"], r["repetition"])]) < 0.2e-6
        assert abs(r["xcorr_lag_samples"]) < 0.5
    s = P.shots[0]
    assert s.units["ldv"] == "m/s" and np.array_equal(s.time, P.t)
    log = " | ".join(s.meta.processing)
    for step in ("impact at", "decoder scale", "cosine correction", "baseline", "aligned", "decoder delay"):
        assert step in log


def _copy_set(run):
    return run.shots.copy()


def test_process_rejects_with_reasons(small_run):
    ss = _copy_set(small_run)
    shots = ss.shots
    by = {(s.meta.particle, s.meta.repetition): s for s in shots}
    by[(1, 1)].channels["ldv"][900] = np.inf                              # saturated LDV
    by[(1, 2)].channels["trigger"][:] = np.random.default_rng(0).normal(0, 5e-3, by[(1, 2)].n_samples)
    edge = by[(1, 3)]                                                      # record starting at the impact
    edge.replace_data(edge.time[195:], {k: v[195:] for k, v in edge.channels.items()}, dict(edge.units))
    late = by[(2, 1)]                  # LDV 3 samples late against the trigger (a wrong impact moment)
    late.channels["ldv"] = np.concatenate([np.full(3, late.ldv[0]), late.ldv[:-3]])
    short = by[(2, 2)]                                                     # record ends too early
    short.replace_data(short.time[:1200], {k: v[:1200] for k, v in short.channels.items()}, dict(short.units))
    v0_31 = by[(3, 1)].meta.striker_velocity_m_s
    by[(3, 1)].meta.striker_velocity_m_s = None              # v0 unknown: estimated from its trigger, kept
    dup = by[(4, 1)].copy()
    dup.meta.source = "dup.csv"
    removed = [s for s in shots if s.meta.particle == 4 and s.meta.repetition == 4]
    ss.shots = [s for s in shots if s not in removed] + [dup]
    ss.errors = [("broken.csv", "line 3, column 2: 'abc' is not a number")]
    P = align.process(ss, t_window=align.LEGACY_WINDOW)     # a fixed window: the short record is at its edge
    rec = {(r["file"], r["particle"], r["repetition"]): r for r in P.records}
    assert len(P.records) == len(ss.shots) + 1
    src = small_run.shots[0].meta.source

    def reason(p, r, file=src):
        return rec[(file, p, r)]["reason"] or ""
    assert reason(1, 1).startswith("saturated LDV")
    assert reason(1, 2).startswith("no impact found")
    assert "edge" in reason(1, 3)
    assert "edge" in reason(2, 2)
    assert reason(2, 1).startswith("alignment disagrees") and rec[(src, 2, 1)]["xcorr_lag_samples"] == \
        pytest.approx(3.0, abs=0.3)
    assert rec[(src, 3, 1)]["status"] == "ok" and rec[(src, 3, 1)]["flags"][0].startswith("v0 estimated")
    assert rec[(src, 3, 1)].v0_estimated_m_s == pytest.approx(v0_31, rel=5e-3)    # anchored on the known v0s
    assert rec[(src, 3, 1)]["striker_velocity_m_s"] is None
    assert rec[("dup.csv", 4, 1)]["reason"].startswith("duplicate")
    assert rec[("broken.csv", None, None)]["reason"].startswith("unreadable")
    assert rec[(src, 1, 1)]["impact_time_s"] is not None      # found, then rejected for the LDV
    assert P.missing[4] == [4] and P.missing[1] == [1, 2, 3]
    assert all(r["status"] == "rejected" for r in P.rejected)
    assert len(P.shots) == sum(r["status"] == "ok" for r in P.records)


def test_process_missing_particle(small_run):
    ss = small_run.shots.copy()
    ss.shots = [s for s in ss.shots if s.meta.particle != 3]
    P = align.process(ss, xcorr_check=False)
    assert P.missing == {3: [1, 2, 3, 4]}
    assert all(r["xcorr_lag_samples"] is None for r in P.records)


def test_process_threshold_and_window_options(small_run):
    P = align.process(small_run.shots, method="threshold", t_window=None, dt=0.5e-6)
    assert P.options["method"] == "threshold"
    assert P.t[1] - P.t[0] == pytest.approx(0.5e-6)
    truth = {(s["particle"], s["repetition"]): s["impact_time_s"] for s in small_run.truth["shots"]}
    lag = [r["impact_time_s"] - truth[(r["particle"], r["repetition"])] for r in P.records]
    assert min(lag) > 3e-6     # the threshold instant is late
    with pytest.raises(ValueError, match="t_window"):
        align.process(small_run.shots, t_window=(1e-3, 0.0))


def test_process_jobs_equal_serial(small_run):
    a = align.process(small_run.shots, jobs=1)
    b = align.process(small_run.shots, jobs=2)
    assert [r["impact_time_s"] for r in a.records] == [r["impact_time_s"] for r in b.records]
    assert np.array_equal(a.shots[3].ldv, b.shots[3].ldv)


def test_process_accepts_plain_list_without_experiment(small_run):
    P = align.process(list(small_run.shots)[:4], xcorr_check=False)
    assert P.delay_s == 0.0 and P.experiment is None and len(P.shots) == 4
    assert isinstance(small_run.shots, ShotSet)


def test_resample_coarser_grid_is_antialiased():
    n = 4096
    k = np.arange(n)
    low = np.sin(2 * np.pi * 0.05 * k)           # below the output Nyquist (0.25 of the input rate)
    high = np.sin(2 * np.pi * 0.4 * k)           # above it: must not alias into the output
    x = np.arange(200, 1800) * 2.0
    out = align.resample(low + high, 0.0, DT, x * DT)
    assert np.max(np.abs(out - np.sin(2 * np.pi * 0.05 * x))) < 5e-3


def test_process_nothing_ok_lists_reasons(small_run):
    ss = small_run.shots.copy()
    for s in ss:
        s.channels["ldv"][10] = np.inf
    P = align.process(ss)
    assert P.shots == [] and all(r["reason"].startswith("saturated LDV") for r in P.records)
    with pytest.raises(ValueError, match="saturated LDV"):
        align.process(ss, t_window=None)
    from ldvkit import stitch
    with pytest.raises(ValueError, match="no ok shot"):
        stitch.stitch(P)


@pytest.mark.parametrize("overrange", ["inf", "clip"])
def test_saturated_ldv_rejected_both_ways(overrange):
    """Over-range as +-inf or as a flat top at the ADC rail (synth overrange='clip') is rejected."""
    cfg = synth.SynthConfig(scale_m_s_per_V=0.05, overrange=overrange)      # peaks beyond +-10 V
    run = synth.generate("R1", repetitions=2, particles=[1, 9], config=cfg, seed=1)
    lsb = run.truth["adc_lsb_V"]
    peak_V = {(s["particle"], s["repetition"]): s["peak_velocity_m_s"] * math.cos(math.pi / 4) / 0.05
              for s in run.truth["shots"]}
    noise_V = {(s["particle"], s["repetition"]): s["ldv_noise_V"] for s in run.truth["shots"]}
    truth = {k: v > 10.0 - 2 * lsb for k, v in peak_V.items()}
    P = align.process(run.shots)
    n_rejected = 0
    for r in P.records:
        sat = bool(truth[(r["particle"], r["repetition"])])
        if overrange == "inf" or r["status"] == "rejected":
            assert (r["status"] == "rejected") == sat
        else:
            # a clip within the noise is flagged, not rejected; a pulse that only just touches the rail (within
            # an ADC step and the noise) looks like a quantized peak and is not flagged: never a flag without a rail
            key = (r["particle"], r["repetition"])
            flagged = any("possible LDV clipping" in f for f in r["flags"])
            assert sat or not flagged
            if peak_V[key] > 10.0 + 4 * noise_V[key]:
                assert flagged
        if sat and r["status"] == "rejected":
            assert r["reason"].startswith("saturated LDV")
            n_rejected += 1
    assert n_rejected >= 1


def test_no_false_saturation_and_negative_polarity():
    cfg = synth.SynthConfig(trigger_polarity=-1)
    run = synth.generate("R1", repetitions=3, particles=list(range(1, 35)), config=cfg, seed=9)
    P = align.process(run.shots)
    assert run.experiment.trigger.polarity == -1
    assert [r["reason"] for r in P.records if r["status"] != "ok"] == []
    flat = run.shots[0].copy()
    flat.channels["ldv"][:] = 0.0
    rec = align.process(ShotSet([flat], run.experiment), xcorr_check=False).records[0]
    # issue 9: a constant LDV record (a particle the pulse does not reach within the record, on a
    # quantized recorder) is kept at rest and flagged, no longer rejected
    assert rec["status"] == "ok" and any("constant" in f for f in rec["flags"])
    assert rec.has_flag(align.FlagCode.AT_REST)


def _ldv_late(shot, n):
    shot.channels["ldv"] = np.concatenate([np.full(n, shot.ldv[0]), shot.ldv[:-n]])


def test_xcorr_tolerance_and_two_repetitions(small_run):
    ss = small_run.shots.copy()
    _ldv_late(next(s for s in ss if (s.meta.particle, s.meta.repetition) == (5, 2)), 1)
    by = {(r["particle"], r["repetition"]): r for r in align.process(ss, tolerance_samples=0.5).records}
    assert by[(5, 2)]["status"] == "rejected" and by[(5, 2)]["xcorr_lag_samples"] == pytest.approx(1.0, abs=0.2)
    by = {(r["particle"], r["repetition"]): r for r in align.process(ss).records}      # default 2 samples
    assert by[(5, 2)]["status"] == "ok"
    # with only two repetitions, a disagreement is flagged on both, neither rejected
    two = ShotSet([s for s in ss if s.meta.particle == 3 and s.meta.repetition <= 2], ss.experiment)
    _ldv_late(two.shots[1], 4)
    recs = align.process(two).records
    assert [r["status"] for r in recs] == ["ok", "ok"]
    assert all(any("disagree" in f for f in r["flags"]) for r in recs)
    assert recs[1]["xcorr_lag_samples"] == pytest.approx(2.0, abs=0.2)     # half of the 4-sample difference


def test_auto_window_falls_back_when_no_record_covers_the_default():
    """Records of 50 us before and 1 ms after the trigger cannot hold -0.1..1.5 ms: the default
    ("auto") aligns them on the window they all cover and says so; an explicit window rejects them."""
    cfg = synth.SynthConfig(pre_trigger_s=5e-5, post_trigger_s=1e-3)
    run = synth.generate("AR2", repetitions=2, n_beads=6, config=cfg, seed=4)
    auto = align.process(run.shots, t_window="auto")         # the former default
    assert auto.options["window_fallback"] is True
    default = align.process(run.shots)                      # the records' span: the same window
    assert np.array_equal(default.t, auto.t) and default.window.rule == "records"
    assert len(auto.shots) == 12 and all(r["status"] == "ok" for r in auto.records)
    assert -5e-5 < auto.t[0] < 0 < auto.t[-1] < 1e-3
    fixed = align.process(run.shots, t_window=align.LEGACY_WINDOW)
    assert not fixed.shots and fixed.options["window_fallback"] is False
    assert all(r["reason"].startswith("trigger at the record's edge") for r in fixed.records)
    with pytest.raises(ValueError, match="t_window"):
        align.process(run.shots, t_window="largest")


def test_no_clipping_flag_on_unclipped_synth_shots():
    """A quantized slow peak (several equal samples at the top, far from the ADC rail) is no clip."""
    n = 0
    for case in ("R1", "AR1", "R2"):
        P = align.process(synth.generate(case, repetitions=5, seed=3).shots)
        n += sum(r.has_flag(align.FlagCode.POSSIBLE_CLIPPING) for r in P.records)
    assert n == 0


def test_former_impact_estimate_names_warn():
    est = align.find_impact(make_shot(-4.5 * DT))
    with pytest.deprecated_call(match="impact_offset_samples"):
        assert est.lag_samples == est.impact_offset_samples
    with pytest.deprecated_call(match="fit_residual_V"):
        assert est.residual_rms_V == est.fit_residual_V
