"""ldvkit.align.impact: the impact moment on hand-made signals and against synthetic truth."""
import numpy as np
import pytest

from ldvkit import align, synth

from _align_shots import DT, make_shot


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


def test_former_impact_estimate_names_warn():
    est = align.find_impact(make_shot(-4.5 * DT))
    with pytest.deprecated_call(match="impact_offset_samples"):
        assert est.lag_samples == est.impact_offset_samples
    with pytest.deprecated_call(match="fit_residual_V"):
        assert est.residual_rms_V == est.fit_residual_V
