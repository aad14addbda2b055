"""Analysis on maps with a missing particle (a NaN row), as a real experiment often has."""
import numpy as np
import pytest

import sim
from ldvkit import SurfaceMap, analysis


@pytest.fixture(scope="module")
def maps():
    res = sim.simulate(sim.paper_chain("AR2", n_beads=40), t_end=1.2e-3, sample_rate=1e6)
    full = SurfaceMap.from_result(res, particles=range(1, 31))
    gap = SurfaceMap.from_result(res, particles=range(1, 31))
    gap.v = gap.v.copy()
    gap.v[:, 14] = np.nan                       # particle 15 not measured
    return full, gap


def test_pulse_speed_skips_a_missing_particle(maps):
    full, gap = maps
    v_full = analysis.pulse_speed(full).pulse_speed_m_s
    sp = analysis.pulse_speed(gap)
    assert np.isfinite(sp.pulse_speed_m_s)
    assert sp.pulse_speed_m_s == pytest.approx(v_full, rel=0.01)
    assert np.isnan(sp.pulse_speed_profile["speed_m_s"][14])


def test_leading_pulse_energy_with_a_gap_is_nan_only_where_the_window_covers_it(maps):
    full, gap = maps
    ef = analysis.leading_pulse_energy(full, n_particles=7)
    eg = analysis.leading_pulse_energy(gap, n_particles=7)
    covers = np.abs(ef.centre[0] - 15) <= 3              # window centre (particle number) near the gap
    ok = np.isfinite(ef.mean) & ~covers
    assert ok.sum() > 100
    # next to the gap, the contact with the missing particle comes from Newton's law on the
    # measured neighbour (Savitzky-Golay acceleration) instead of the Hertz law: 1e-5 of E0 here
    np.testing.assert_allclose(eg.mean[ok], ef.mean[ok], rtol=1e-4, atol=1e-9)
    assert np.all(np.isnan(eg.mean[covers & np.isfinite(ef.mean)]))
