"""ldvkit.surface.SurfaceMap: shapes, statistics over repetitions (ldvkit._stats), selection, from_result."""
import numpy as np
import pytest

import sim
from ldvkit._stats import grid_step, nan_stats
from ldvkit.surface import SurfaceMap


def _map(n_rep=3, n_p=5, n_t=40):
    t = np.arange(n_t) * 1e-6 - 5e-6
    rng = np.random.default_rng(2)
    v = rng.normal(size=(n_rep, n_p, n_t))
    return SurfaceMap(t, np.arange(3, 3 + n_p), v, np.arange(n_p) * 0.02, np.full(n_p, 0.03),
                      np.arange(n_p) % 2 == 0, np.full((n_rep, n_p), 0.94), 0.94, 0.028,
                      np.full(n_p - 1, 7e9), "rescaled", np.array([1, 2, 4]) if n_rep == 3 else None)


def test_shapes_and_derived():
    m = _map()
    assert (m.n_rep, m.n_p, m.n_t) == (3, 5, 40) and m.dt == pytest.approx(1e-6) and m.sample_rate == pytest.approx(1e6)
    assert m.E0_J == pytest.approx(0.5 * 0.028 * 0.94 ** 2)
    with pytest.raises(ValueError, match="t has shape"):
        SurfaceMap(np.arange(3), [1], np.zeros((1, 1, 4)), [0], [1], [True], 0.9, 0.9)
    with pytest.raises(ValueError, match="positions_m has shape"):
        SurfaceMap(np.arange(4), [1], np.zeros((1, 1, 4)), [0, 1], [1], [True], 0.9, 0.9)
    two = SurfaceMap(np.arange(4.0), [1, 2], np.zeros((2, 4)), [0, 1], [1, 1], [1, 1], 0.9, 0.9)
    assert two.v.shape == (1, 2, 4) and two.striker_velocity_m_s.shape == (1, 2)
    assert list(two.repetitions) == [1]


def test_statistics_over_repetitions_ignore_missing_traces():
    m = _map()
    m.v[1, 2] = np.nan                         # repetition 2 of particle 5 missing
    m.v[:, 4] = np.nan
    m.v[0, 4] = 1.0                            # particle 7: one repetition only
    mean, std = m.mean(), m.std()
    assert np.allclose(mean[2], (m.v[0, 2] + m.v[2, 2]) / 2)
    assert np.allclose(std[2], np.abs(m.v[0, 2] - m.v[2, 2]) / np.sqrt(2))
    assert np.allclose(mean[4], 1.0) and np.isnan(std[4]).all()      # one repetition: no error bar
    assert np.allclose(mean[0], m.v[:, 0].mean(axis=0)) and np.allclose(std[0], m.v[:, 0].std(axis=0, ddof=1))
    assert list(m.count()) == [3, 3, 2, 3, 1] and m.missing[1, 2] and not m.missing[0, 2]


def test_nan_stats_and_grid_step_rules():
    m, s, n = nan_stats(np.full((2, 3), np.nan))
    assert np.isnan(m).all() and np.isnan(s).all() and (n == 0).all()
    m, s, n = nan_stats(np.array([[1.0, np.inf], [3.0, 2.0]]), axis=0, ddof=0)
    assert m.tolist() == [2.0, 2.0] and s.tolist() == [1.0, 0.0] and n.tolist() == [2, 1]
    assert grid_step(np.arange(5) * 0.5) == 0.5 and np.isnan(grid_step([])) and np.isnan(grid_step([1.0]))
    assert np.isnan(_map(n_t=1).dt)


def test_select_keeps_contacts_consistent():
    m = _map()
    sub = m.select(particles=(4, 6), t_window=(0.0, 1e-5), repetitions=[1, 4])
    assert list(sub.particles) == [4, 5, 6] and list(sub.repetitions) == [1, 4]
    assert sub.t[0] >= 0 and sub.t[-1] <= 1e-5 and sub.v.shape == (2, 3, sub.t.size)
    assert sub.bead_beta.shape == (2,) and np.all(sub.bead_beta == 7e9)
    gap = m.select(particles=[3, 5, 6])
    assert np.isnan(gap.bead_beta[0]) and gap.bead_beta[1] == 7e9
    with pytest.raises(ValueError, match="selection is empty"):
        m.select(particles=(50, 60))


def test_from_result_matches_the_simulation():
    chain = sim.paper_chain("R1", n_beads=6)
    res = sim.simulate(chain, 0.1e-3, striker=sim.Striker(0.94), sample_rate=1e6)
    m = SurfaceMap.from_result(res, particles=[2, 3, 5])
    assert m.stitching == "simulation" and list(m.particles) == [2, 3, 5]
    assert np.array_equal(m.v[0], res.v[[1, 2, 4]]) and np.allclose(m.positions_m, chain.positions[[1, 2, 4]])
    assert m.bead_beta[0] == pytest.approx(chain.bead_beta[1]) and np.isnan(m.bead_beta[1])
    assert m.v0_nominal == pytest.approx(0.94)
    with pytest.raises(ValueError, match="particles must lie in 1..6"):
        SurfaceMap.from_result(res, particles=[7])


def test_fs_is_the_deprecated_name_of_sample_rate():
    m = _map()
    with pytest.deprecated_call(match=r"SurfaceMap\.fs is deprecated .* use SurfaceMap\.sample_rate"):
        assert m.fs == m.sample_rate


def test_striker_beta_is_the_simulations_own_contact():
    """from_result carries the striker-bead 1 contact sim integrated (a striker of another radius than
    bead 1's); select keeps it; a map without a striker has none."""
    mat = sim.CHROME_STEEL
    ch = sim.Chain(np.array([9.5e-3, 8e-3, 9.5e-3, 8e-3]), material=mat)
    res = sim.simulate(ch, 2e-4, sim.Striker(0.5, radius=6e-3), sample_rate=1e6)
    m = SurfaceMap.from_result(res)
    # the Hertz law for two spheres: beta = 4/3 E* sqrt(R*), 1/E* = 2 (1 - nu^2) / E, 1/R* = 1/r1 + 1/r2
    e_star = mat.E / (2.0 * (1.0 - mat.nu ** 2))
    r_star = 1.0 / (1.0 / 6e-3 + 1.0 / 9.5e-3)
    assert m.striker_beta == pytest.approx(4.0 / 3.0 * e_star * np.sqrt(r_star), rel=1e-12)
    assert m.select(particles=(1, 2)).striker_beta == m.striker_beta
    # the mass-only default (a map read from stitched.h5): a sphere of the chain's material
    assert SurfaceMap(m.t, m.particles, m.v, m.positions_m, m.masses_kg, m.heavy, m.striker_velocity_m_s,
                      0.5, res.striker.mass, chain=ch).striker_beta == pytest.approx(m.striker_beta, rel=1e-12)
    free = sim.simulate(ch, 2e-4, None, initial_velocity=np.array([0.5, 0, 0, 0]), sample_rate=1e6)
    assert SurfaceMap.from_result(free).striker_beta is None
    with pytest.raises(ValueError, match="striker_beta"):
        SurfaceMap(m.t, m.particles, m.v, m.positions_m, m.masses_kg, m.heavy, 0.5, 0.5, striker_beta=-1.0)
