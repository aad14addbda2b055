"""ldvkit.align.process: the pipeline's records, options, workers and errors."""
import numpy as np
import pytest

from ldvkit import align, stitch, synth
from ldvkit.shot import ShotSet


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


def test_process_nothing_ok_lists_reasons(small_run):
    ss = small_run.shots.copy()
    for s in ss:
        s.channels["ldv"][10] = np.inf
    P = align.process(ss)
    assert P.shots == [] and all(r["reason"].startswith("saturated LDV") for r in P.records)
    with pytest.raises(ValueError, match="saturated LDV"):
        align.process(ss, t_window=None)
    with pytest.raises(ValueError, match="no ok shot"):
        stitch.stitch(P)
