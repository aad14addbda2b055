"""ldvkit.align.repetitions: the cross-check of each particle's repetitions (lags, tolerance, the compared span)."""
import numpy as np
import pytest

from ldvkit import align, synth
from ldvkit.records import FlagCode, ReasonCode
from ldvkit.shot import ShotSet


@pytest.fixture(scope="module")
def small_run():
    return synth.generate("R1", repetitions=4, particles=[1, 2, 3, 4, 5], seed=21)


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


@pytest.fixture(scope="module")
def run():
    return synth.generate("R1", repetitions=3, particles=list(range(1, 7)), seed=41)


def _key(r):
    return r.particle, r.repetition


def test_no_signal_is_flagged_never_rejected(run):
    ss = run.shots.copy()
    rng = np.random.default_rng(3)
    for s in ss:
        if s.meta.particle == 5:      # the LDV of particle 5 holds noise only (e.g. the beam lost the bead)
            s.channels["ldv"] = rng.normal(0.0, 0.01, s.n_samples)
    P = align.process(ss)
    five = [r for r in P.records if r.particle == 5]
    assert len(five) == 3 and all(r.ok for r in five)
    assert all(r.has_flag(FlagCode.NO_SIGNAL) for r in five) and all(r.xcorr_lag_samples is None for r in five)
    assert all("no signal to cross-check" in f for r in five for f in r.flags)
    others = [r for r in P.records if r.particle != 5]
    assert all(r.ok and not r.has_flag(FlagCode.NO_SIGNAL) for r in others)
    # the former rule compares noise with noise (random lags)
    assert all(r.xcorr_lag_samples is not None for r in align.process(ss, xcorr_span="all").records
               if r.particle == 5)


def test_rejection_names_the_compared_span(run):
    ss = run.shots.copy()
    late = next(s for s in ss if (s.meta.particle, s.meta.repetition) == (3, 2))
    late.channels["ldv"] = np.concatenate([np.full(3, late.ldv[0]), late.ldv[:-3]])
    P = align.process(ss)
    r = next(r for r in P.records if _key(r) == (3, 2))
    assert r.reason_code is ReasonCode.REPETITIONS_DISAGREE and r.xcorr_lag_samples == pytest.approx(3.0, abs=0.3)
    assert " over t = " in r.reason and " ms" in r.reason
    lo, hi = (float(x) for x in r.reason.split(" over t = ")[1].split(" ms")[0].split(".."))
    assert P.t[0] * 1e3 - 1e-3 <= lo < 0.1 and lo < hi <= P.t[-1] * 1e3 + 1e-3    # from before the pulse
    assert sum(not x.ok for x in P.records) == 1
