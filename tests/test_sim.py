"""Tests of sim against known answers: contact law, conservation laws, Hertz rescaling, an
independent high-precision integration, Nesterenko's solitary-wave speed, validation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import sim

E, NU, RHO = 210e9, 0.29, 7810.0
R_HEAVY = 9.525e-3


def beta_spheres(r1, r2):
    return 2 * E / (3 * (1 - NU**2)) * math.sqrt(r1 * r2 / (r1 + r2))


def beta_wall(r):
    return 2 * E * math.sqrt(r) / (3 * (1 - NU**2))


# ----------------------------------------------------------------------------- chains
def test_material_and_chrome_steel():
    assert sim.CHROME_STEEL == sim.Material(210e9, 0.29, 7810.0)
    with pytest.raises(ValueError, match="nu"):
        sim.Material(210e9, 0.6, 7810)
    with pytest.raises(ValueError, match="E"):
        sim.Material(-1, 0.3, 7810)


def test_paper_chain_table():
    expected = {"AR1": (19.050, 32), "R1": (15.978, 34), "AR2": (13.333, 38), "R2": (11.839, 39)}
    ratios = {"AR1": 1.0, "R1": 0.59, "AR2": 0.34, "R2": 0.24}
    for case, (d_light, n) in expected.items():
        c = sim.paper_chain(case)
        assert c.name == case and c.n_beads == n
        assert c.wall_right and not c.wall_left
        assert c.radii[0] == pytest.approx(9.525e-3) and c.radii[1] == pytest.approx(d_light / 2e3)
        assert c.masses[1] / c.masses[0] == pytest.approx(ratios[case], abs=0.006)
        assert c.masses[0] == pytest.approx(4 / 3 * math.pi * R_HEAVY**3 * RHO)
    assert sim.paper_chain("r1", n_beads=300).n_beads == 300
    with pytest.raises(ValueError, match="Unknown case: 'R9'"):
        sim.paper_chain("R9")


def test_chain_attributes():
    c = sim.paper_chain("R2", n_beads=5)
    np.testing.assert_array_equal(c.heavy, [True, False, True, False, True])
    assert sim.paper_chain("AR1", 4).heavy.all()
    r = c.radii
    np.testing.assert_allclose(c.positions, [r[0], 2 * r[0] + r[1], 2 * r[0] + 2 * r[1] + r[2],
                                             2 * (r[0] + r[1] + r[2]) + r[3],
                                             2 * (r[0] + r[1] + r[2] + r[3]) + r[4]])
    np.testing.assert_allclose(c.bead_beta, [beta_spheres(r[i], r[i + 1]) for i in range(4)], rtol=1e-14)
    striker = sim.Striker(0.94)
    cb = c.contact_beta(striker)
    assert cb.size == c.n_contacts(striker) == 6
    assert cb[0] == pytest.approx(beta_spheres(R_HEAVY, r[0]), rel=1e-14)
    assert cb[-1] == pytest.approx(beta_wall(r[-1]), rel=1e-14)
    both = sim.Chain(r, wall_left=True, wall_right=True)
    cb2 = both.contact_beta()
    assert cb2.size == 6 and cb2[0] == pytest.approx(beta_wall(r[0]), rel=1e-14)


def test_diatomic_chain():
    c = sim.diatomic_chain(6, R_HEAVY, mass_ratio=0.34)
    assert c.masses[1] / c.masses[0] == pytest.approx(0.34, rel=1e-12)
    assert c.wall_right and c.name is None
    c2 = sim.diatomic_chain(4, R_HEAVY, light_radius=5e-3, wall=False)
    np.testing.assert_allclose(c2.radii, [R_HEAVY, 5e-3, R_HEAVY, 5e-3])
    assert not c2.wall_right
    assert sim.diatomic_chain(3, R_HEAVY).heavy.all()
    with pytest.raises(ValueError, match="not both"):
        sim.diatomic_chain(4, R_HEAVY, light_radius=5e-3, mass_ratio=0.5)


def test_masses_override_and_striker_mass():
    c = sim.Chain([R_HEAVY] * 3, masses=[0.03, 0.028, 0.028])
    assert c.masses[0] == 0.03
    s = sim.Striker(1.0, radius=R_HEAVY)
    assert s.mass == pytest.approx(4 / 3 * math.pi * R_HEAVY**3 * RHO)
    res = sim.simulate(c, 1e-5)
    assert res.striker.radius == R_HEAVY and res.striker.mass == pytest.approx(s.mass)


# ----------------------------------------------------------------------------- physics
@pytest.fixture(scope="module")
def ar1_short():
    return sim.simulate(sim.paper_chain("AR1", 30), t_end=2e-3, sample_rate=1e7)


def test_contact_law(ar1_short):
    res = ar1_short
    f = res.forces()
    assert f.shape == (31, res.n_t)  # striker-1, 1-2, ..., 29-30, 30-wall
    assert np.all(f >= 0)
    u = np.vstack([res.striker_u, res.u, np.zeros(res.n_t)])
    d = np.maximum(u[:-1] - u[1:], 0.0)
    beta = res.chain.contact_beta(res.striker)
    np.testing.assert_allclose(f, beta[:, None] * d**1.5, rtol=1e-12, atol=1e-12 * f.max())
    # the force is compressive only: open contacts carry zero
    assert np.all(f[(u[:-1] - u[1:]) <= 0] == 0)
    assert f[0].max() > 100  # the impact happened


@pytest.mark.parametrize("method, tol", [("rk4", 5e-8), ("rkn4", 5e-8), ("verlet", 1e-4)])
def test_energy_conservation(method, tol):
    res = sim.simulate(sim.paper_chain("R1", 30), t_end=3e-3, method=method)
    e = res.total_energy()
    e0 = 0.5 * res.striker.mass * 0.94**2
    assert e[0] == pytest.approx(e0, rel=1e-15)
    assert res.energy_error() < tol
    # the pulse has spread through the chain and reflected: a real test
    assert np.abs(res.v[-1]).max() > 0.1


def test_particle_energy_bookkeeping(ar1_short):
    res = ar1_short
    en = res.particle_energy()
    f = res.forces()
    beta = res.chain.contact_beta(res.striker)
    pot = 0.4 * f ** (5 / 3) * beta[:, None] ** (-2 / 3)  # full potential of each contact
    ke_striker = 0.5 * res.striker.mass * res.striker_v**2
    # sum of E_n misses half of the striker and wall contacts (DESIGN.md)
    np.testing.assert_allclose(en.sum(0) + ke_striker + 0.5 * pot[0] + 0.5 * pot[-1], res.total_energy(),
                               rtol=1e-10)


def test_momentum_before_wall_and_wall_impulse():
    chain = sim.paper_chain("R1", 12)
    res = sim.simulate(chain, t_end=1.5e-3, sample_rate=1e7)
    p = res.striker.mass * res.striker_v + chain.masses @ res.v
    f_wall = res.forces()[-1]
    first = np.flatnonzero(f_wall > 0)[0]
    assert first > 10
    # before the wall is touched momentum is conserved to rounding
    np.testing.assert_allclose(p[:first], p[0], rtol=1e-12)
    # afterwards the wall impulse accounts for the change: p(t) = p0 - int F_wall dt
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (f_wall[1:] + f_wall[:-1]) / res.sample_rate)])
    np.testing.assert_allclose(p, p[0] - impulse, atol=2e-5 * p[0])
    assert impulse[-1] > 0.5 * p[0]  # the wall really pushed back


def test_hertz_rescaling_identity():
    chain = sim.paper_chain("R1", 40)
    v0, v1 = 0.94, 0.5
    s = v1 / v0
    base = sim.simulate(chain, 1e-3, sim.Striker(v0), dt=1e-7)
    scaled = base.rescale(v1)
    # direct run on the rescaled grid: identical steps, so agreement to rounding
    direct = sim.simulate(chain, scaled.t[-1] * (1 + 1e-12), sim.Striker(v1), dt=scaled.dt,
                          sample_rate=scaled.sample_rate)
    assert direct.n_t == scaled.n_t
    np.testing.assert_allclose(scaled.t, direct.t, rtol=1e-12)
    np.testing.assert_allclose(scaled.v, direct.v, atol=1e-9 * v1)
    np.testing.assert_allclose(scaled.u, direct.u, atol=1e-9 * np.abs(direct.u).max())
    np.testing.assert_allclose(scaled.forces(), direct.forces(), atol=1e-8 * direct.forces().max())
    assert scaled.forces().max() == pytest.approx(base.forces().max() * s**1.2, rel=1e-9)
    assert scaled.total_energy()[0] == pytest.approx(base.total_energy()[0] * s**2, rel=1e-12)
    # on the ordinary 1 MHz grid with the ordinary step, the leading pulse agrees too
    plain = sim.simulate(chain, 1e-3, sim.Striker(v1), dt=1e-7)
    from scipy.interpolate import CubicSpline

    for bead in (10, 20, 30):
        ref = CubicSpline(scaled.t, scaled.v[bead - 1])(plain.t[plain.t <= scaled.t[-1]])
        got = plain.v[bead - 1, : ref.size]
        assert np.max(np.abs(got - ref)) < 1e-5 * v1


def _reference_rhs(radii, m_striker, r_striker):
    """Independent numpy equations of motion: striker + beads + right wall."""
    radii = np.asarray(radii)
    r_all = np.concatenate([[r_striker], radii])
    m = np.concatenate([[m_striker], 4 / 3 * np.pi * radii**3 * RHO])
    b = [beta_spheres(r_all[i], r_all[i + 1]) for i in range(r_all.size - 1)] + [beta_wall(radii[-1])]
    b = np.array(b)
    n = m.size

    def rhs(t, y):
        u, v = y[:n], y[n:]
        d = np.concatenate([u[:-1] - u[1:], [u[-1]]])
        f = b * np.maximum(d, 0) ** 1.5
        acc = (np.concatenate([[0.0], f[:-1]]) - f) / m
        return np.concatenate([v, acc])

    return rhs, n


@pytest.mark.parametrize("method, tol", [("rk4", 2e-7), ("rkn4", 1e-7), ("verlet", 2e-4)])
def test_against_dop853(method, tol):
    chain = sim.paper_chain("R2", 5)
    res = sim.simulate(chain, 4e-4, method=method, dt=1e-7, sample_rate=1e6)
    rhs, n = _reference_rhs(chain.radii, res.striker.mass, res.striker.radius)
    y0 = np.zeros(2 * n)
    y0[n] = 0.94
    ref = solve_ivp(rhs, (0, res.t[-1]), y0, method="DOP853", t_eval=res.t, rtol=1e-12, atol=1e-16)
    assert ref.success
    v_sim = np.vstack([res.striker_v, res.v])
    assert np.max(np.abs(v_sim - ref.y[n:])) < tol * 0.94
    u_sim = np.vstack([res.striker_u, res.u])
    assert np.max(np.abs(u_sim - ref.y[:n])) < tol * np.abs(ref.y[:n]).max()
    # the wall reflected the pulse within the run: the striker bounced back
    assert ref.y[n, -1] < 0


def test_nesterenko_solitary_wave_speed():
    chain = sim.diatomic_chain(120, R_HEAVY, wall=False)
    res = sim.simulate(chain, 3e-3, sample_rate=1e7)
    f = res.forces()  # row c: bead c - bead c+1 (row 0 is the striker)

    def peak(row):
        k = int(np.argmax(row))
        y0, y1, y2 = row[k - 1:k + 2]
        dk = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        return (k + dk) / res.sample_rate, y1 - 0.25 * (y0 - y2) * dk

    (ta, fa), (tb, fb) = peak(f[40]), peak(f[100])
    speed = 60 * 2 * R_HEAVY / (tb - ta)
    fm = 0.5 * (fa + fb)
    assert fa == pytest.approx(fb, rel=1e-6)  # a steady solitary wave
    vs = 0.6802 * (2 * E / (2 * R_HEAVY * RHO**1.5 * (1 - NU**2))) ** (1 / 3) * fm ** (1 / 6)
    assert speed == pytest.approx(vs, rel=0.02)


def test_paper_setup_energy_error_below_1e8():
    """R1, 300 beads, 20 ms, RK4, dt = 1e-7 s, v0 = 0.94 m/s: paper reports 4e-5, we need < 1e-8."""
    res = sim.simulate(sim.paper_chain("R1", 300), 20e-3, sim.Striker(0.94), dt=1e-7, method="rk4")
    assert res.n_t == 20001 and res.u.shape == (300, 20001)
    assert res.energy_error() < 1e-8


# ----------------------------------------------------------------------------- options
def test_no_striker_initial_velocity():
    chain = sim.paper_chain("AR1", 10)
    v_init = np.zeros(10)
    v_init[0] = 0.5
    res = sim.simulate(chain, 1e-3, striker=None, initial_velocity=v_init)
    assert res.striker is None and res.v0 is None and res.striker_u is None
    assert res.forces().shape == (10, res.n_t)
    assert res.energy_error() < 1e-7
    p = chain.masses @ res.v
    first = np.flatnonzero(res.forces()[-1] > 0)[0]
    np.testing.assert_allclose(p[:first], p[0], rtol=1e-12)
    with pytest.raises(ValueError, match="striker"):
        res.rescale(1.0)


def test_initial_gap_delays_impact():
    chain = sim.paper_chain("AR1", 5)
    gap = np.zeros(chain.n_contacts(sim.Striker()))
    gap[0] = 10e-6  # striker contact
    res = sim.simulate(chain, 1e-4, initial_gap=gap, sample_rate=1e7)
    t_contact = 10e-6 / 0.94
    moving = res.t[np.abs(res.v[0]) > 0]
    assert moving[0] == pytest.approx(t_contact, abs=2e-7)
    assert res.energy_error() < 1e-7


def test_precompression_equilibrium_and_energy():
    chain = sim.Chain([R_HEAVY] * 8, wall_left=True, wall_right=True)
    v_init = np.zeros(8)
    v_init[3] = 1e-3
    res = sim.simulate(chain, 1e-3, striker=None, initial_velocity=v_init, precompression=10.0)
    f = res.forces()
    np.testing.assert_allclose(f[:, 0], 10.0, rtol=1e-12)
    assert res.energy_error() < 1e-8
    # at rest, the precompressed chain stays in equilibrium
    still = sim.simulate(sim.paper_chain("R1", 6), 2e-4, striker=None, precompression=5.0)
    assert np.abs(still.u).max() < 1e-15


def test_damping_dissipates_and_refuses_rescale():
    chain = sim.paper_chain("AR1", 20)
    res = sim.simulate(chain, 2e-3, damping=20.0)
    e = res.total_energy()
    assert e[-1] < 0.99 * e[0]
    assert np.all(np.diff(e) <= 1e-12 * e[0])  # a dashpot only takes energy away
    assert np.all(res.forces() >= 0)
    with pytest.raises(ValueError, match="damped"):
        res.rescale(0.5)
    zero = sim.simulate(chain, 2e-3, damping=0.0)
    plain = sim.simulate(chain, 2e-3)
    np.testing.assert_allclose(zero.v, plain.v, atol=1e-12)


def test_progress_chunks_match_single_call():
    chain = sim.paper_chain("R1", 20)
    a = sim.simulate(chain, 5e-4, progress=True, method="rkn4")
    b = sim.simulate(chain, 5e-4, progress=False, method="rkn4")
    np.testing.assert_array_equal(a.v, b.v)


def test_sampling_grid_and_dt_adjustment():
    chain = sim.paper_chain("R1", 8)
    res = sim.simulate(chain, 1e-4, dt=1.5e-7, sample_rate=1e6)
    assert res.dt == pytest.approx(1e-6 / 7)
    np.testing.assert_allclose(res.t, np.arange(101) * 1e-6)
    assert res.striker_u[0] == 0 and res.striker_v[0] == 0.94 and np.all(res.v[:, 0] == 0)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, match", [
    (dict(method="euler"), "Unknown method: 'euler'"),
    (dict(dt=2e-6, sample_rate=1e5), "dt=2e-06 s is not small"),
    (dict(dt=-1e-7), "dt=-1e-07"),
    (dict(sample_rate=2e7), "above 1/dt"),
    (dict(t_end=0), "t_end"),
    (dict(initial_velocity=[0.1, 0.2]), "initial_velocity has 2 values"),
    (dict(damping=1.0, method="rkn4"), "damping is only implemented"),
    (dict(damping=-1.0), "damping has a negative"),
    (dict(initial_gap=[-1e-6] * 6), "initial_gap has a negative"),
    (dict(initial_gap=[0.0] * 3), "initial_gap has 3 values"),
    (dict(precompression=-1.0), "precompression"),
    (dict(striker=None), "nothing moves"),
])
def test_validation_errors(kwargs, match):
    chain = sim.paper_chain("R1", 5)
    with pytest.raises(ValueError, match=match):
        sim.simulate(chain, **{"t_end": 1e-4, **kwargs})


def test_validation_errors_objects():
    with pytest.raises(ValueError, match="radius of bead 2 is -0.001 m"):
        sim.Chain([0.01, -0.001])
    with pytest.raises(ValueError, match="radii must be numbers"):
        sim.Chain(["a", "b"])
    with pytest.raises(ValueError, match="masses has 1 values"):
        sim.Chain([0.01, 0.01], masses=[0.03])
    with pytest.raises(ValueError, match="striker velocity"):
        sim.Striker(velocity=-1)
    with pytest.raises(ValueError, match="t_end"):
        sim.simulate(sim.paper_chain("R1", 3), t_end="soon")
    with pytest.raises(ValueError, match="left wall and a striker"):
        sim.simulate(sim.Chain([0.01] * 3, wall_left=True), 1e-4)
    with pytest.raises(ValueError, match="n_beads"):
        sim.paper_chain("R1", n_beads=0)
    res = sim.simulate(sim.paper_chain("R1", 4), 1e-5)
    with pytest.raises(ValueError, match="v0"):
        res.rescale(-1.0)


def test_contact_time_estimate():
    """The Hertz contact time of two equal spheres: 2.94 (m*^2 / (beta^2 v))^(1/5) * (5/4)^(2/5)."""
    chain = sim.Chain([R_HEAVY], wall_right=False)
    striker = sim.Striker(1.0).resolved(chain)
    m_star = striker.mass / 2
    beta = beta_spheres(R_HEAVY, R_HEAVY)
    tau = 2.9432 * (5 * m_star / (4 * beta)) ** 0.4
    assert sim.contact_time(chain, striker) == pytest.approx(tau, rel=1e-12)
    # and it is the real one: the two-sphere collision lasts that long
    res = sim.simulate(chain, 2 * tau, striker, sample_rate=1e8, dt=1e-8)
    closed = res.t[res.forces()[0] > 0]
    assert closed[-1] - closed[0] == pytest.approx(tau, rel=1e-3)
