"""ldvkit.align.shot_checks: the per-shot checks, each rejection with its reason (saturation, clipping, edges)."""
import math

import numpy as np
import pytest

from ldvkit import align, synth
from ldvkit.shot import ShotSet


@pytest.fixture(scope="module")
def small_run():
    return synth.generate("R1", repetitions=4, particles=[1, 2, 3, 4, 5], seed=21)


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


def test_no_clipping_flag_on_unclipped_synth_shots():
    """A quantized slow peak (several equal samples at the top, far from the ADC rail) is no clip."""
    n = 0
    for case in ("R1", "AR1", "R2"):
        P = align.process(synth.generate(case, repetitions=5, seed=3).shots)
        n += sum(r.has_flag(align.FlagCode.POSSIBLE_CLIPPING) for r in P.records)
    assert n == 0
