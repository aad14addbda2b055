"""Block-wise analysis (issue 9, scale): results do not depend on the block size.

The tracker is checked against the whole-array formula it replaced; the map analyses are run with blocks of
a few values (many blocks, every boundary exercised) and with one block holding the whole map.
"""
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import sim
from ldvkit import SurfaceMap, analysis
from ldvkit import _blocks
from ldvkit.analysis import leading_peak
from ldvkit._blocks import map_view


def _whole_array_leading_peak(v, fraction=0.3, floor=None):
    """The tracker as one expression on the whole array (the formula before it went block-wise)."""
    w = np.where(np.isnan(v), -np.inf, np.asarray(v, dtype=float))
    left = np.concatenate([np.full_like(w[..., :1, :], -np.inf), w[..., :-1, :]], axis=-2)
    right = np.concatenate([w[..., 1:, :], np.full_like(w[..., :1, :], -np.inf)], axis=-2)
    vmax = np.max(w, axis=-2, keepdims=True)
    cand = (w >= left) & (w >= right) & (w > fraction * vmax) & (w > 0)
    if floor is not None:
        fl = np.asarray(floor, dtype=float)
        if fl.ndim > 0:
            fl = np.nan_to_num(fl, nan=np.inf)[..., None]
        cand &= w > fl
    pos = np.arange(w.shape[-2]).reshape((-1, 1))
    return np.maximum.accumulate(np.max(np.where(cand, pos, -1), axis=-2), axis=-1)


def _random_field(rng, n_rep, n_p, n_t):
    """Noise with pulses moving forward, a few missing traces and missing samples."""
    v = rng.normal(scale=0.05, size=(n_rep, n_p, n_t))
    for r in range(n_rep):
        for start in rng.integers(0, n_t, size=2):
            for k in range(n_t - start):
                v[r, min(n_p - 1, k // 3), start + k] += 1.0
    v[rng.random((n_rep, n_p)) < 0.15] = np.nan                   # missing traces
    v[rng.random(v.shape) < 0.02] = np.nan                        # missing samples
    return v


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("block", [1, 7, "n_t", None])
def test_leading_peak_block_wise_equals_whole_array(seed, block):
    rng = np.random.default_rng(seed)
    n_rep, n_p, n_t = 2, int(rng.integers(2, 12)), int(rng.integers(5, 60))
    v = _random_field(rng, n_rep, n_p, n_t)
    floor = [None, 0.2, np.where(rng.random((n_rep, n_p)) < 0.2, np.nan, 0.1)][seed % 3]
    got = leading_peak(v, floor=floor, block=n_t if block == "n_t" else block)
    want = _whole_array_leading_peak(v, floor=floor)
    np.testing.assert_array_equal(got, want)
    assert got.shape == (n_rep, n_t) and np.all(np.diff(got, axis=-1) >= 0)
    assert (got >= 0).any()                                       # the pulses were found: not a trivial -1


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 9), st.integers(1, 40), st.integers(1, 45),
       st.floats(0.05, 0.95))
def test_leading_peak_any_block_size(seed, n_p, n_t, block, fraction):
    rng = np.random.default_rng(seed)
    v = _random_field(rng, 1, n_p, n_t)[0]                        # 2-D input: (n_p, n_t)
    np.testing.assert_array_equal(leading_peak(v, fraction=fraction, block=block),
                                  _whole_array_leading_peak(v, fraction=fraction))


def test_leading_peak_block_argument_checked():
    with pytest.raises(ValueError, match="block"):
        leading_peak(np.zeros((3, 4)), block=0)


# ------------------------------------------------------------------------------------ map analyses
@pytest.fixture(scope="module")
def measured_like():
    """A 24-bead AR1 chain struck at 0.94 m/s, 3 repetitions with noise, pre-impact samples and a missing trace."""
    chain = sim.paper_chain("AR1", n_beads=24)
    res = sim.simulate(chain, t_end=1.2e-3, striker=sim.Striker(velocity=0.94), sample_rate=1e6)
    base = SurfaceMap.from_result(res)
    pre = 60
    t = np.concatenate([-np.arange(pre, 0, -1) * base.dt, base.t])
    rng = np.random.default_rng(3)
    v = np.concatenate([np.zeros((3, base.n_p, pre)), np.repeat(base.v, 3, axis=0)], axis=-1)
    v += rng.normal(scale=1e-3, size=v.shape)
    v[1, 9] = np.nan                                               # a missing trace
    v[2, 15, 500:520] = np.nan                                     # missing samples
    return SurfaceMap(t, base.particles, v, base.positions_m, base.masses_kg, base.heavy, 0.94, 0.94,
                      striker_mass_kg=res.striker.mass, bead_beta=base.bead_beta, chain=chain)


def _run_all(m):
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {
            "energy": analysis.leading_pulse_energy(m, n_particles=7),
            "track": analysis.track_pulse(m),
            "width": analysis.solitary_wave_width(m),
            "freq": analysis.frequency_map(m),
            "wk": analysis.wavenumber_map(m, mode="heavy", nfft=32, frame_step=3),
        }


@pytest.mark.parametrize("block_values", [1, 37, 1000])
def test_map_analyses_do_not_depend_on_the_block_size(measured_like, monkeypatch, block_values):
    m = measured_like
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", m.v.size)         # one block: the whole map at once
    whole = _run_all(m)
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", block_values)     # blocks of one or a few particles/samples
    parts = _run_all(m)
    e1, e2 = whole["energy"], parts["energy"]
    assert np.isfinite(e1.mean).sum() > 100                         # the pulse was tracked and summed
    np.testing.assert_array_equal(e2.centre, e1.centre)
    # sums in the same order; only the Savitzky-Golay edge fit (lstsq over the block's traces) may differ
    np.testing.assert_allclose(e2.curves, e1.curves, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(np.isnan(e2.curves), np.isnan(e1.curves))
    t1, t2 = whole["track"], parts["track"]
    np.testing.assert_array_equal(t2.arrival_s, t1.arrival_s)
    np.testing.assert_array_equal(t2.peak_velocity_m_s, t1.peak_velocity_m_s)
    np.testing.assert_allclose(t2.peak_force_N, t1.peak_force_N, rtol=1e-12)
    w1, w2 = whole["width"], parts["width"]
    assert w1.n_frames > 50
    np.testing.assert_array_equal(w2.counts, w1.counts)
    np.testing.assert_array_equal(w2.threshold_m_s, w1.threshold_m_s)
    assert w2.wavelength_particles == w1.wavelength_particles
    np.testing.assert_allclose(parts["freq"][1], whole["freq"][1], rtol=1e-12)
    np.testing.assert_allclose(parts["wk"][2], whole["wk"][2], rtol=1e-12)


def test_solitary_wave_width_of_a_moving_triangle_across_blocks(monkeypatch):
    # a triangular pulse moving one particle per 4 samples, 7 particles wide (n + 1 = 8) at even samples and
    # 5 wide (6) at odd ones; a missing trace at particle 30 removes exactly the frames whose block touches it
    n_p, n_t = 60, 200
    n = np.arange(n_p)
    c = 8 + np.arange(n_t) // 4
    half = np.where(np.arange(n_t) % 2 == 0, 4.0, 3.0)
    v = np.clip(1 - np.abs(n[:, None] - c[None, :]) / half[None, :], 0, None)
    v[30] = np.nan
    m = SurfaceMap(np.arange(n_t) * 1e-6, n + 1, v, n * 0.019, np.ones(n_p), np.ones(n_p, bool), 1.0, 1.0)
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", 5 * n_p)           # 5 frames per block
    w = analysis.solitary_wave_width(m)
    h = half.astype(int)
    clear = (c - h >= 0) & (c + h < n_p) & ~((c - h <= 30) & (c + h >= 30))   # block c-h+1 .. c+h-1
    want = np.where(clear, 2 * h, np.nan)                           # n = 2 h - 1 particles above 0, + 1
    np.testing.assert_array_equal(w.widths[0], want)
    assert w.n_frames == int(clear.sum()) > 100
    monkeypatch.setattr(_blocks, "BLOCK_VALUES", v.size)
    np.testing.assert_array_equal(analysis.solitary_wave_width(m).widths, w.widths)


def test_map_view_is_the_selection_without_a_copy(measured_like):
    m = measured_like
    view = map_view(m, 1, 4, 11)
    sel = m.select(particles=(int(m.particles[4]), int(m.particles[10])), repetitions=[int(m.repetitions[1])])
    assert np.shares_memory(view.v, m.v) and not np.shares_memory(sel.v, m.v)
    for name in ("t", "particles", "v", "positions_m", "masses_kg", "heavy", "striker_velocity_m_s", "bead_beta",
                 "repetitions"):
        np.testing.assert_array_equal(getattr(view, name), getattr(sel, name), err_msg=name)
    assert view.chain is m.chain and view.striker_mass_kg == m.striker_mass_kg


def test_release_plans_then_transforms_still_work():
    x = np.random.default_rng(0).normal(size=(4, 256))
    f, P = analysis.frequency_spectrum(x, 1e6)
    analysis.release_plans()
    f2, P2 = analysis.frequency_spectrum(x, 1e6)
    np.testing.assert_array_equal(P2, P)


# ------------------------------------------------------------------------------------ the report's ranges
def test_report_particle_range_is_the_selection_without_a_copy(measured_like):
    from ldvkit.report.quantities import _particle_range
    m = measured_like
    keep = np.r_[0:10, 11:m.n_p]                                    # particle 11 not in the map: a jump
    g = m.select(particles=[int(p) for p in m.particles[keep]])
    for run in [(2, 9), (1, 24), (5, 20), (12, 12)]:
        view, sel = _particle_range(g, run), g.select(particles=run)
        assert np.shares_memory(view.v, g.v)
        for name in ("t", "particles", "v", "positions_m", "masses_kg", "heavy", "striker_velocity_m_s",
                     "bead_beta", "repetitions"):
            np.testing.assert_array_equal(getattr(view, name), getattr(sel, name), err_msg=f"{run} {name}")
    assert np.isnan(_particle_range(g, (5, 20)).bead_beta).sum() == 1   # the contact across the jump


def test_compute_quantities_on_a_sub_range_as_with_select(measured_like, monkeypatch):
    from ldvkit.report import quantities as Q
    v = measured_like.v.copy()
    v[:, 0] = np.nan                                                # particle 1 missing: every run starts at 2
    v[:, -1] = np.nan
    m = SurfaceMap(measured_like.t, measured_like.particles, v, measured_like.positions_m, measured_like.masses_kg,
                   measured_like.heavy, 0.94, 0.94, striker_mass_kg=measured_like.striker_mass_kg,
                   bead_beta=measured_like.bead_beta, chain=measured_like.chain)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        q = Q.compute_quantities(m)
        monkeypatch.setattr(Q, "_particle_range", lambda smap, run: smap.select(particles=run))
        q_sel = Q.compute_quantities(m)
    assert q.runs["energy"] == (2, 23) and q.notes == q_sel.notes
    np.testing.assert_array_equal(q.energy["mean"], q_sel.energy["mean"])
    assert np.isfinite(q.energy["mean"]).any()
    for mode in q_sel.wavenumber:
        np.testing.assert_array_equal(q.wavenumber[mode]["power"], q_sel.wavenumber[mode]["power"])
    assert q.pulse_speed_m_s == q_sel.pulse_speed_m_s and np.isfinite(q.pulse_speed_m_s)
    assert q.wavelength_particles == q_sel.wavelength_particles
