"""The impact velocity of shots without a stated one, estimated from their trigger peaks (ldvkit.align.v0)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ldvkit import align, synth
from ldvkit.align.v0 import GROUP_GAP, estimate_v0, trigger_peak
from ldvkit.records import FlagCode, ShotRecord


def _rec(peak, v0=None, particle=1):
    r = ShotRecord(f"p{particle}_{peak}.csv", particle, 1, striker_velocity_m_s=v0)
    r.trigger_peak_V, r.trigger_peak_std_V = peak, 1e-3
    if v0 is None:
        r.flag(FlagCode.V0_UNKNOWN)
    return r


def test_trigger_peak_is_the_parabola_vertex_not_the_largest_sample():
    t = np.arange(400) * 1e-6
    for t_pk in (200.0e-6, 200.3e-6, 200.5e-6):
        y = 4.0 * np.exp(-0.5 * ((t - t_pk) / 25e-6) ** 2) + 0.01
        h, s = trigger_peak(y, 0.01, 5e-3)
        assert h == pytest.approx(4.0, rel=2e-4) and s == pytest.approx(5e-3 / math.sqrt(3.5))
    assert trigger_peak(np.minimum(y, 3.0), 0.0, clipped=True) == (None, None)


def test_force_law_exponent_and_the_anchor_on_known_shots():
    g = 4.0 / 0.94 ** 1.2                                 # V per (m/s)^(6/5)
    known = [_rec(g * v ** 1.2, v) for v in (0.90, 0.94, 0.97)]
    unknown = [_rec(g * v ** 1.2) for v in (0.5, 0.93, 1.9)]
    out = estimate_v0(known + unknown, 0.94)
    assert out.anchor == "known v0" and out.n_estimated == 3
    assert [r.v0_estimated_m_s for r in unknown] == pytest.approx([0.5, 0.93, 1.9], rel=1e-12)
    assert all(r.flag_codes == [FlagCode.V0_ESTIMATED] for r in unknown)
    assert all(r.v0_estimated_m_s is None for r in known)


def test_nominal_anchor_and_velocity_groups():
    g = 3.0
    slow = [_rec(g * v ** 1.2) for v in (0.92, 0.94, 0.96)]
    fast = [_rec(g * v ** 1.2) for v in (1.48, 1.50, 1.52, 1.51)]
    out = estimate_v0(slow + fast, 0.94)
    assert len(out.groups) == 2 and [gr["n"] for gr in out.groups] == [3, 4]
    # without the traces, the largest group is the nominal one
    assert math.exp(np.mean(np.log([r.v0_estimated_m_s for r in fast]))) == pytest.approx(0.94)
    # ties go to the slower group; a reference (the model's peak speeds) picks the group its LDV places there
    for r in slow + fast:
        r.v0_estimated_m_s = None
        r.ldv_peak_m_s, r.ldv_peak_time_s = 0.7 * (0.92 if r in slow else 1.5), 1e-3
    estimate_v0(slow + fast, 1.5, reference=lambda p, t: 0.7 * 1.5)
    assert math.exp(np.mean(np.log([r.v0_estimated_m_s for r in fast]))) == pytest.approx(1.5)
    assert GROUP_GAP < math.log(1.5 / 0.94)


@settings(max_examples=3, deadline=None)
@given(scatter=st.floats(0.0, 0.05), seed=st.integers(0, 2 ** 31))
def test_estimates_on_synth_folders_without_the_column(scatter, seed):
    cfg = synth.SynthConfig(v0_std_m_s=0.94 * scatter)
    run = synth.generate("R1", repetitions=3, particles=list(range(1, 9)), seed=seed, config=cfg)
    truth = {(s["particle"], s["repetition"]): s["striker_velocity_m_s"] for s in run.truth["shots"]}
    shots = run.shots.copy()
    for s in shots:
        s.meta.striker_velocity_m_s = None
    p = align.process(shots)
    ok = [r for r in p.records if r.ok]
    assert len(ok) >= 0.98 * len(p.records)
    est = np.array([r.v0_estimated_m_s for r in ok])
    true = np.array([truth[(r.particle, r.repetition)] for r in ok])
    k = math.exp(np.mean(np.log(est / true)))            # the nominal anchor: the sample mean's own scatter
    assert abs(k - 1) <= 3 * scatter / math.sqrt(true.size) + 2e-3
    assert np.sqrt(np.mean((est / true / k - 1) ** 2)) < 2e-3
