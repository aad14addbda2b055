"""sim's helpers for what the sweep and the paper used to rebuild by hand: Result.view, E0, light_radius."""
import numpy as np
import pytest

import sim
from sim.chain import light_radius


@pytest.fixture(scope="module")
def run():
    ch = sim.paper_chain("R1", 24)
    return sim.simulate(ch, t_end=1.5e-3, striker=sim.Striker(0.94), sample_rate=250e3)


def test_view_shares_memory_and_keeps_the_physics(run):
    w = run.view(beads=slice(5, 12), samples=slice(10, 200, 3))
    for a, b in ((w.t, run.t), (w.u, run.u), (w.v, run.v)):
        assert np.shares_memory(a, b)
    assert w.striker is None and w.chain.n_beads == 7 and not w.chain.wall_right
    assert np.array_equal(w.v, run.v[5:12, 10:200:3])
    # the contacts between the beads kept are the full run's (contact c: between beads c and c + 1, striker first)
    full = run.forces()[:, 10:200:3]
    assert np.allclose(w.forces(), full[6:12], rtol=1e-14, atol=0)


def test_view_of_samples_keeps_striker_walls_and_energies(run):
    i = 137
    w = run.view(samples=slice(i, i + 1))
    assert np.shares_memory(w.striker_v, run.striker_v) and np.shares_memory(w.u, run.u)
    assert np.array_equal(w.particle_energy()[:, 0], run.particle_energy()[:, i])
    assert w.total_energy()[0] == pytest.approx(run.total_energy()[i], rel=1e-14)
    tail = run.view(beads=slice(20, None))
    assert tail.chain.wall_right and np.allclose(tail.forces()[-1], run.forces()[-1], rtol=1e-14, atol=0)


def test_view_refuses_copies_and_bad_beads(run):
    with pytest.raises(ValueError, match="slice"):
        run.view(samples=[1, 2, 3])
    with pytest.raises(ValueError, match="consecutive"):
        run.view(beads=slice(0, 10, 2))


def test_view_of_a_damped_run_keeps_each_contacts_coefficient():
    ch = sim.paper_chain("AR1", 8)
    c = np.linspace(1.0, 3.0, ch.n_contacts(sim.Striker(0.94).resolved(ch)))
    res = sim.simulate(ch, t_end=4e-4, striker=sim.Striker(0.94), damping=c, sample_rate=250e3)
    w = res.view(beads=slice(2, 6))
    assert np.allclose(w.forces(), res.forces()[3:6], rtol=1e-13, atol=0)
    head = res.view(beads=slice(0, 3))
    assert head.striker is not None and np.allclose(head.forces(), res.forces()[:3], rtol=1e-13, atol=0)


def test_striker_energy_is_half_m_v_squared(run):
    st = run.striker
    assert run.E0 == 0.5 * st.mass * 0.94 ** 2
    assert run.total_energy()[0] == pytest.approx(run.E0, rel=1e-12)     # all of E(0) is the striker's
    assert sim.Striker(0.94).kinetic_energy is None                     # mass unknown until resolved


@pytest.mark.parametrize("ratio", [1.0, 0.59, 0.3428, 0.02, 2.5])
def test_light_radius_gives_the_mass_ratio(ratio):
    r = light_radius(9.525e-3, ratio)
    m = sim.CHROME_STEEL.sphere_mass
    assert m(r) / m(9.525e-3) == pytest.approx(ratio, rel=1e-12)
    if ratio <= 1:
        ch = sim.diatomic_chain(4, 9.525e-3, mass_ratio=ratio)
        assert ch.radii[1] == r
    with pytest.raises(ValueError, match="mass_ratio"):
        light_radius(9.525e-3, 0.0)
