"""Dissipative contact laws in sim: restitution scaling laws and reference numbers, chain tables, the energy
ledger, drag, the force clip, today's dashpot unchanged, HDF5 round trip and bad input.

Reference numbers: /work/shared/physics/dissipation.md (docs/DESIGN.md, "Dissipation"): chrome steel, heavy bead
19.05 mm, light 15.978 mm; [num] values from an independent RK4 integrator.
"""

import subprocess
import sys

import h5py
import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

import sim
from sim import _kernels
from sim.result import _system

D = sim.Dissipation
R_H = 19.05e-3 / 2
R_L = 15.978e-3 / 2
STEEL = sim.CHROME_STEEL

# laws with the coefficient that gives e_HH = 0.99 at 0.94 m/s (dissipation.md), A from the synth example
REALISTIC = {
    "dashpot": D("dashpot", c=4.449),
    "kuwabara-kono": D("kuwabara-kono", A=1.05e-7),
    "hunt-crossley": D("hunt-crossley", alpha=0.01075),
    "power": D("power", gamma=5.207, p=1.75),
    "hysteretic": D("hysteretic", eps=0.9801),
    "drag": D(None, drag_tau=0.02),
    "dashpot+drag": D("dashpot", c=6.0, drag_tau=0.02),
}


# ----------------------------------------------------------------------------- binary collisions
@pytest.mark.parametrize("c, row", [
    (1.0, [(0.9965, 0.9957, 0.9980), (0.9971, 0.9965, 0.9984), (0.9974, 0.9969, 0.9985), (0.9977, 0.9972, 0.9987)]),
    (6.0, [(0.9791, 0.9747, 0.9879), (0.9832, 0.9796, 0.9903), (0.9848, 0.9815, 0.9912), (0.9866, 0.9837, 0.9922)]),
    (20.0, [(0.9332, 0.9196, 0.9607), (0.9458, 0.9347, 0.9683), (0.9509, 0.9407, 0.9713),
            (0.9565, 0.9474, 0.9746)]),
])
def test_dashpot_restitution_table(c, row):
    """e for heavy-heavy / heavy-light / heavy-on-wall at 0.1, 0.3, 0.5, 0.94 m/s (dissipation.md)."""
    v = [0.1, 0.3, 0.5, 0.94]
    law = D("dashpot", c=c)
    got = np.stack([sim.restitution(law, v, r1=R_H, r2=R_H), sim.restitution(law, v, r1=R_H, r2=R_L),
                    sim.restitution(law, v, r1=R_H)], axis=1)
    np.testing.assert_allclose(got, np.array(row), atol=6e-5)


@pytest.mark.parametrize("law", [D("dashpot", c=4.449), D("hunt-crossley", alpha=0.01075),
                                 D("power", gamma=5.207, p=1.75), D("hysteretic", eps=0.9801)])
def test_coefficients_for_e_099(law):
    """The coefficients that give e_HH = 0.99 at 0.94 m/s (dissipation.md)."""
    assert sim.restitution(law, 0.94, r1=R_H, r2=R_H) == pytest.approx(0.99, abs=6e-5)


V = np.array([0.05, 0.1, 0.2, 0.5, 1.0, 2.0])


def _slope(e):
    return np.polyfit(np.log(V), np.log(1.0 - e), 1)[0]


@pytest.mark.parametrize("law, q, g_over_beta, const", [
    (D("dashpot", c=0.05), 0.0, None, 1.7874),
    (D("kuwabara-kono", A=1e-9), 0.5, 1.5e-9, 1.1534),
    (D("hunt-crossley", alpha=1e-4), 1.5, 1.5e-4, 0.6667),
])
def test_small_loss_scaling(law, q, g_over_beta, const):
    """1 - e = C_q (g/mu) (mu/beta)^((2q+2)/5) v^((4q-1)/5) for F_d = g d^q d' (small loss): the exponents
    -1/5 (dashpot), +1/5 (Kuwabara-Kono), 1 (Hunt-Crossley, 1 - e -> alpha v) and the constants C_q."""
    e = sim.restitution(law, V, r1=R_H, r2=R_H)
    m = float(STEEL.sphere_mass(R_H))
    mu = m / 2
    beta = float(sim.hertz_beta(STEEL, R_H, R_H))
    g = law.c if g_over_beta is None else g_over_beta * beta
    assert _slope(e) == pytest.approx((4 * q - 1) / 5, abs=2e-3)
    pred = const * (g / mu) * (mu / beta) ** ((2 * q + 2) / 5) * V ** ((4 * q - 1) / 5)
    np.testing.assert_allclose((1 - e) / pred, 1.0, atol=1e-3)


def test_hunt_crossley_loss_is_alpha_v_for_every_pair():
    law = D("hunt-crossley", alpha=1e-4)
    for r2 in (R_H, R_L, None):
        e = sim.restitution(law, V, r1=R_H, r2=r2)
        np.testing.assert_allclose((1 - e) / (1e-4 * V), 1.0, atol=5e-4)


@pytest.mark.parametrize("p", [1.5, 1.6, 1.75, 2.0, 2.3])
def test_power_law_exponent(p):
    e = sim.restitution(D("power", gamma=0.01, p=p), V, r1=R_H, r2=R_H)
    assert _slope(e) == pytest.approx(p - 6 / 5, abs=2e-3)


def test_power_law_quarter_exponents_are_continuous():
    """p = n/4 takes products of square roots instead of pow: no jump against a neighbouring p."""
    chain = sim.paper_chain("R1", 12)
    a = sim.simulate(chain, 5e-4, dissipation=D("power", gamma=5.207, p=1.75))
    b = sim.simulate(chain, 5e-4, dissipation=D("power", gamma=5.207, p=1.75 + 1e-9))
    np.testing.assert_allclose(a.v, b.v, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.dissipated_energy(), b.dissipated_energy(), rtol=1e-7)


@njit(cache=True)
def _powpos_many(x, p):
    out = np.empty_like(x)
    ph = np.float64(np.float32(p))
    c = _kernels._pow_constants()
    for i in range(x.size):
        out[i] = _kernels._powpos(x[i], ph, p - ph, p * _kernels._INV_LN2, c)
    return out


@pytest.mark.parametrize("p", [0.3, 1.2345, 1.7, 2.3, 3.9])
def test_vectorised_rate_power_against_pow(p):
    """The power law's |d'|^p off the quarter exponents (adds, multiplies, one division, bit casts; no libm call,
    so it vectorises) is within 4 ulp of pow from 1e-300 to 100 (median 0 ulp), subnormals included; plain Python
    (NUMBA_DISABLE_JIT) computes the same bits."""
    rng = np.random.default_rng(7)
    x = np.concatenate([10.0 ** rng.uniform(-300, 2, 20000), 10.0 ** rng.uniform(-8, 1, 20000),
                        rng.uniform(0.5, 2.0, 5000), [1.0, 2.0, 0.5, 2.0 ** -1022, 1e-310, 5e-324]])
    got, want = _powpos_many(x, p), x ** p
    normal = want >= 2.0 ** -1022
    ulp = np.abs(got - want)[normal] / np.spacing(want[normal])
    assert ulp.max() <= 4 and np.median(ulp) == 0
    np.testing.assert_allclose(got[~normal], want[~normal], rtol=0, atol=2 * 5e-324)
    ph = float(np.float32(p))
    c = _kernels._pow_constants.py_func()
    py = [_kernels._powpos.py_func(xi, ph, p - ph, p * _kernels._INV_LN2, c) for xi in x[::997]]
    np.testing.assert_array_equal(py, got[::997])


def test_hysteretic_restitution_is_sqrt_eps_at_every_speed():
    for eps in (0.5, 0.9, 0.9801):
        e = sim.restitution(D("hysteretic", eps=eps), V, r1=R_H, r2=R_L)
        np.testing.assert_allclose(e, np.sqrt(eps), atol=2e-6)
    assert sim.restitution(D("hysteretic", eps=1.0), 0.5, r1=R_H) == pytest.approx(1.0, abs=1e-7)


def test_restitution_shapes_and_lossless():
    law = D("kuwabara-kono", A=1e-7)
    assert isinstance(sim.restitution(law, 0.5, r1=R_H), float)
    assert sim.restitution(law, [[0.2, 0.5]], r1=R_H).shape == (1, 2)
    assert sim.restitution(D(None), 0.5, r1=R_H, r2=R_L) == pytest.approx(1.0, abs=1e-7)
    # drag is not a contact law: left out of e
    assert sim.restitution(D("dashpot", c=6.0, drag_tau=1e-4), 0.94, r1=R_H, r2=R_H) == pytest.approx(0.9866,
                                                                                                        abs=6e-5)


# ----------------------------------------------------------------------------- chains (dissipation.md tables)
def _lead(res, n, v0=0.94):
    """Leading peak of bead n: max of v_n in the 0.12 ms after v_n first exceeds 0.05 v0."""
    vn = res.v[n - 1]
    i0 = int(np.argmax(vn > 0.05 * v0))
    return float(vn[i0:i0 + int(round(0.12e-3 * res.sample_rate)) + 1].max())


def _row(case, n, law):
    res = sim.simulate(sim.paper_chain(case, n), 2e-3, dissipation=law, sample_rate=2e6)
    e = res.total_energy()
    v5 = _lead(res, 5)
    return (v5, _lead(res, 30) / v5, _lead(res, 29) / v5, e[np.searchsorted(res.t, 1e-3)] / e[0], e[-1] / e[0]), res


# (v5, 30/5, 29/5, E1/E0, E2/E0) for AR1 (32 beads) and R1 (34)
TABLE = [
    (None, (0.6454, 0.9927, 0.9927, 1, 1), (0.6566, 0.7470, 0.7158, 1, 1)),
    (D("dashpot", c=1.0), (0.6429, 0.9807, 0.9812, 0.967, 0.935), (0.6542, 0.7388, 0.7088, 0.959, 0.925)),
    (D("dashpot", c=4.449), (0.6343, 0.9408, 0.9428, 0.861, 0.747), (0.6457, 0.7125, 0.6861, 0.836, 0.719)),
    (D("dashpot", c=6.0), (0.6304, 0.9235, 0.9261, 0.818, 0.676), (0.6420, 0.7014, 0.6766, 0.789, 0.648)),
    (D("dashpot", c=23.11), (0.5910, 0.7600, 0.7681, 0.488, 0.251), (0.6038, 0.6085, 0.5978, 0.466, 0.273)),
    (D("hysteretic", eps=0.9801), (0.6278, 0.9019, 0.9054, 0.769, 0.609), (0.6393, 0.6937, 0.6676, 0.798, 0.668)),
    (D(None, drag_tau=0.02), (0.6429, 0.9734, 0.9741, 0.949, 0.892), (0.6544, 0.7335, 0.7032, 0.946, 0.890)),
]


@pytest.mark.parametrize("law, ar1, r1", TABLE, ids=[(t[0].describe() if t[0] else "lossless") for t in TABLE])
def test_chain_table(law, ar1, r1):
    """Leading peaks, peak ratios and E(1 ms), E(2 ms) of the paper chains (dissipation.md). The hysteretic
    rows agree to 1e-4 (the branch switches at a step boundary, within 0.1 us of the turning point)."""
    for case, n, want in (("AR1", 32, ar1), ("R1", 34, r1)):
        got, res = _row(case, n, law)
        np.testing.assert_allclose(got[:3], want[:3], atol=1.2e-4, err_msg=case)
        np.testing.assert_allclose(got[3:], want[3:], atol=6e-4, err_msg=case)
        if law is not None:
            assert res.energy_error() < 3e-8  # AR1's own lossless run is 3e-8 here (wall and striker re-contacts)


def test_hunt_crossley_chain_against_an_independent_integrator():
    """AR1 HC row of dissipation.md, and R1 bead 5 against scipy's DOP853 on the same equations.

    (dissipation.md's R1 Hunt-Crossley row, v5 = 0.6441, and its AR1 E1, E2 disagree with both integrators
    here at the 4e-4 / 3e-3 level; its AR1 peaks agree.)"""
    law = D("hunt-crossley", alpha=0.01075)
    got, _ = _row("AR1", 32, law)
    np.testing.assert_allclose(got[:3], (0.6331, 0.9386, 0.9407), atol=1.2e-4)
    chain = sim.paper_chain("R1", 34)
    st = sim.Striker(0.94).resolved(chain)
    m, beta, off, fext, c, mask = _system(chain, st, None, None, None)
    k = m.size

    def rhs(t, y):
        u = np.concatenate([[0.0], y[:k], [0.0]])
        v = np.concatenate([[0.0], y[k:], [0.0]])
        d = u[:-1] - u[1:]
        dp = np.maximum(d, 0.0)
        f = np.where(d > 0, np.maximum(beta * dp ** 1.5 * (1 + 1.5 * 0.01075 * (v[:-1] - v[1:])), 0.0), 0.0)
        return np.concatenate([y[k:], (f[:-1] - f[1:]) / m])

    y0 = np.zeros(2 * k)
    y0[k] = 0.94
    res = sim.simulate(chain, 3.5e-4, dissipation=law, sample_rate=2e6)
    sol = solve_ivp(rhs, (0, res.t[-1]), y0, t_eval=res.t, method="DOP853", rtol=1e-11, atol=1e-14, max_step=2e-7)
    np.testing.assert_allclose(res.v[4], sol.y[k + 5], atol=2e-7)
    np.testing.assert_allclose(res.striker_v, sol.y[k], atol=2e-7)


@pytest.mark.parametrize("law, want", [
    (None, (0.9928, 0.9928, 0.9927, 0.9929)),
    (D("dashpot", c=4.449), (0.9275, 0.9356, 0.9428, 0.9491)),
    (D("hunt-crossley", alpha=0.01075), (0.9788, 0.9655, 0.9407, 0.8971)),
    (D("hysteretic", eps=0.9801), (0.9053, 0.9053, 0.9053, 0.9053)),
])
def test_ar1_peak_ratio_against_striker_velocity(law, want):
    """AR1 bead29/bead5 at 0.235 / 0.47 / 0.94 / 1.88 m/s: only the v0 dependence tells the laws apart."""
    chain = sim.paper_chain("AR1", 32)
    got = []
    for v0 in (0.235, 0.47, 0.94, 1.88):
        res = sim.simulate(chain, 2.5e-3, sim.Striker(v0), dissipation=law, sample_rate=2e6,
                           dt=min(1e-7, 1e-7 * (0.94 / v0) ** 0.2))
        got.append(_lead(res, 29, v0) / _lead(res, 5, v0))
    np.testing.assert_allclose(got, want, atol=1.2e-4)


# ----------------------------------------------------------------------------- the energy ledger
@pytest.mark.parametrize("name", list(REALISTIC))
def test_ledger_closes_for_every_law(name):
    """E_mech + W = E0 to <= 1e-8 at dt = 1e-7 s (AR1, 32 beads, the first 1 ms: the impact, the striker's
    release and the pulse down the chain) while W itself is 5-30 % of E0, and to <= 2.5e-9 at dt = 5e-8 s: the
    ledger's error is the integrator's (contact onsets and releases, ~h^2.5), not a missing term."""
    chain = sim.paper_chain("AR1", 32)
    res = sim.simulate(chain, 1e-3, dissipation=REALISTIC[name])
    w = res.dissipated_energy()
    e = res.total_energy()
    assert w.shape == (res.n_t,) and w[0] == 0.0 and np.all(np.diff(w) > -1e-12 * e[0])
    assert 0.05 < w[-1] / e[0] < 0.5
    assert res.energy_error() <= 1e-8
    assert np.max(np.abs(e + w - e[0])) / e[0] == res.energy_error()
    fine = sim.simulate(chain, 1e-3, dissipation=REALISTIC[name], dt=5e-8)
    assert fine.energy_error() <= 2.5e-9


@pytest.mark.parametrize("name", list(REALISTIC))
def test_ledger_on_the_resonant_chain(name):
    """R1, 34 beads, 1 ms: the lossless run's own error is 5.7e-9 (the elastic impact at t = 0); the laws
    stay within 1.5e-8 at dt = 1e-7 s (Kuwabara-Kono 1.1e-8: its force vanishes 1.5 A before the contact
    opens, inside two steps) and within 3.5e-9 at dt = 5e-8 s."""
    chain = sim.paper_chain("R1", 34)
    assert sim.simulate(chain, 1e-3, dissipation=REALISTIC[name]).energy_error() <= 1.5e-8
    assert sim.simulate(chain, 1e-3, dissipation=REALISTIC[name], dt=5e-8).energy_error() <= 3.5e-9


START_STEPPED = {**{k: v for k, v in REALISTIC.items() if "dashpot" not in k},
                 "power p=1.7": D("power", gamma=5.207, p=1.7), "kuwabara-kono+drag": D("kuwabara-kono", A=1.05e-7,
                                                                                       drag_tau=0.02)}


@pytest.mark.parametrize("name", list(START_STEPPED))
def test_sub_stepped_start_closes_the_ledger(name):
    """R1, 34 beads, 1 ms, dt = 1e-7 s: the striker touches bead 1 at zero overlap, so the first steps land on the
    contact force's singular onset; alone they cost the ledger 5.7e-9 E0 (Kuwabara-Kono, drag and both together
    went to 1.1e-8 here before). The laws other than the dashpot integrate their first 10 steps at dt / 10: that
    error is gone (< 1e-10 at the first sample) and the ledger is <= 6e-9. Exactly 10 steps, whatever the
    sampling: a sample of 1 step (10 MHz) gives the same state at 1 us."""
    chain = sim.paper_chain("R1", 34)
    res = sim.simulate(chain, 1e-3, dissipation=START_STEPPED[name])
    e, w = res.total_energy(), res.dissipated_energy()
    assert abs(e[1] + w[1] - e[0]) / e[0] < 1e-10
    assert res.energy_error() <= 6e-9
    fine = sim.simulate(chain, 2e-6, dissipation=START_STEPPED[name], sample_rate=1e7)
    np.testing.assert_allclose(fine.v[:, 10], res.v[:, 1], rtol=1e-13, atol=1e-20)
    assert sim.simulate(chain, 1e-3, dissipation=START_STEPPED[name], dt=5e-8).energy_error() <= 3.5e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic", "drag",
                                  "kuwabara-kono+drag"])
def test_ledger_on_the_paper_setup(name):
    """R1, 300 beads, 20 ms, dt = 1e-7 s: the ledger is <= 1e-8 (the lossless run's own error is 9.4e-9, 5.7e-9 of
    it the elastic impact at t = 0, which the sub-stepped start removes for the laws but the dashpot): 4.7e-9
    (hysteretic) to 9.5e-9 (power, p = 1.75); see benchmarks/README.md."""
    res = sim.simulate(sim.paper_chain("R1", 300), 20e-3, dissipation={**REALISTIC, **START_STEPPED}[name])
    assert res.energy_error() <= 1e-8
    assert res.dissipated_energy()[-1] / res.total_energy()[0] > 0.2


def test_drag_alone_is_exponential():
    """A free bead with drag: v = v0 exp(-t/tau), W = 1/2 m v0^2 (1 - exp(-2 t/tau))."""
    chain = sim.Chain([R_H], wall_left=False, wall_right=False)
    res = sim.simulate(chain, 2e-3, striker=None, initial_velocity=[0.5], dissipation=D(None, drag_tau=1e-3))
    np.testing.assert_allclose(res.v[0], 0.5 * np.exp(-res.t / 1e-3), rtol=1e-12)
    m = chain.masses[0]
    np.testing.assert_allclose(res.dissipated_energy(), 0.5 * m * 0.25 * (1 - np.exp(-2 * res.t / 1e-3)),
                               rtol=1e-11, atol=1e-20)
    assert res.energy_error() < 1e-12


def test_drag_is_on_the_beads_not_the_striker():
    chain = sim.paper_chain("AR1", 4)
    res = sim.simulate(chain, 2e-5, dissipation=D(None, drag_tau=1e-4))
    # before the striker touches anything but bead 1, its momentum changes only by the contact force
    f = res.forces()[0]
    dv = np.diff(res.striker_v)
    assert np.all(dv <= 0)
    free = sim.simulate(sim.Chain([R_H] * 4, wall_left=False, wall_right=False), 2e-5, striker=None,
                        initial_velocity=[0.0, 0.0, 0.0, 0.3], dissipation=D(None, drag_tau=1e-4))
    np.testing.assert_allclose(free.v[3], 0.3 * np.exp(-free.t / 1e-4), rtol=1e-12)
    assert f.max() > 0


def test_force_clip_and_contact_law():
    """A strong dashpot pulls nowhere: forces >= 0, zero on open contacts, and the clip engages (closed
    contacts with zero force while they open)."""
    res = sim.simulate(sim.paper_chain("R1", 12), 1e-3, dissipation=D("dashpot", c=200.0), sample_rate=1e7)
    f = res.forces()
    assert np.all(f >= 0)
    d, su, sv, m, beta, off, fext, c, mask = res._compressions()
    d = d[mask]
    assert np.all(f[d <= 0] == 0)
    assert np.count_nonzero((d > 0) & (f == 0)) > 10
    # Newton: the striker's acceleration is minus its contact force over its mass
    a = np.gradient(res.striker_v, res.t)
    np.testing.assert_allclose(a[5:200], -f[0, 5:200] / res.striker.mass, atol=2e-3 * np.abs(a[5:200]).max())


@pytest.mark.parametrize("name", ["kuwabara-kono", "hunt-crossley", "power", "hysteretic"])
def test_result_forces_follow_the_law(name):
    """Result.forces() (the law on the samples) and the kernel's motion agree: the striker's velocity change is
    minus the time integral of its contact force over its mass."""
    res = sim.simulate(sim.paper_chain("AR1", 6), 2e-4, dissipation=REALISTIC[name], sample_rate=1e7)
    f = res.forces()
    dv = np.concatenate([[0.0], np.cumsum(0.5 * (f[0, 1:] + f[0, :-1]) * np.diff(res.t))]) / res.striker.mass
    np.testing.assert_allclose(res.striker_v - 0.94, -dv, atol=6e-5)  # losses move it by ~1e-2 m/s
    lossless = sim.simulate(sim.paper_chain("AR1", 6), 2e-4, sample_rate=1e7)
    assert not np.allclose(f, lossless.forces(), atol=1e-3 * f.max())
    for r in (res, lossless):       # only some rows: the same numbers
        np.testing.assert_array_equal(r.forces(contacts=[0, 1, 6]), r.forces()[[0, 1, 6]])


# ----------------------------------------------------------------------------- today's dashpot
def _old_damped(chain, t_end, c):
    st = sim.Striker().resolved(chain)
    m, beta, off, fext, cc, mask = _system(chain, st, None, None, c)
    k = m.size
    invm = np.zeros(k + 2)
    invm[1:-1] = 1 / m
    u = np.zeros(k + 2)
    v = np.zeros(k + 2)
    v[1] = st.velocity
    n_t = int(round(t_end * 1e6)) + 1
    ou = np.empty((k, n_t))
    ov = np.empty((k, n_t))
    ou[:, 0], ov[:, 0] = u[1:-1], v[1:-1]
    _kernels.run_rk4_damped(u, v, beta, off, cc, np.zeros(k + 2), invm, 1e-7, 10, n_t - 1, ou, ov, 1)
    return ov


def test_dashpot_results_unchanged_bit_for_bit():
    """damping=c and Dissipation("dashpot", c) give today's run_rk4_damped results bit for bit."""
    chain = sim.paper_chain("R1", 40)
    for c in (6.0, np.linspace(1.0, 5.0, chain.n_contacts(sim.Striker()))):
        ref = _old_damped(chain, 3e-3, c)
        res = sim.simulate(chain, 3e-3, damping=c)
        np.testing.assert_array_equal(res.striker_v, ref[0])
        np.testing.assert_array_equal(res.v, ref[1:])
    via = sim.simulate(chain, 3e-3, dissipation=D("dashpot", c=6.0))
    np.testing.assert_array_equal(via.v, sim.simulate(chain, 3e-3, damping=6.0).v)
    assert via.damping == 6.0 and via.dissipation == D("dashpot", c=6.0)


def test_warmup_with_drag_compiles_every_law_with_and_without_drag():
    """sim.warmup(drag=True), in a fresh process: each law's kernel holds its two specialisations (drag None and
    drag arrays), the power law's two kernels (quarter exponents, any p) included; plain warmup() only the drag-free
    ones and drag alone (the elastic kernel's one)."""
    code = ("import sys, sim; from sim import _kernels as K; sim.warmup(drag=sys.argv[1] == '1'); "
            "ks = list(K._LOSSY.values()) + [K.run_rk4_power_quarter]; "
            "print(' '.join(f'{k.__name__}={len(k.signatures)}' for k in ks))")
    counts = {}
    for drag in ("0", "1"):
        out = subprocess.run([sys.executable, "-c", code, drag], capture_output=True, text=True, check=True).stdout
        counts[drag] = dict(item.split("=") for item in out.split())
    for c in counts.values():            # the elastic kernel serves drag alone (a lossless Dissipation is lossless)
        assert c.pop("run_rk4_elastic") == "1", c
    assert set(counts["1"].values()) == {"2"}, counts["1"]
    assert set(counts["0"].values()) == {"1"}, counts["0"]


def test_lossless_dissipation_equals_the_lossless_kernel():
    chain = sim.paper_chain("R1", 20)
    plain = sim.simulate(chain, 1e-3)
    for law in (D(None), D("kuwabara-kono", A=0.0), D("hysteretic", eps=1.0), D("power", gamma=0.0, p=1.75)):
        res = sim.simulate(chain, 1e-3, dissipation=law)
        np.testing.assert_allclose(res.v, plain.v, rtol=0, atol=1e-12)
        assert np.all(res.dissipated_energy() == 0) and law.lossless


@pytest.mark.parametrize("name", ["dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic"])
def test_drag_free_kernel_is_the_limit_of_weak_drag(name):
    """Each law has a drag-free kernel and one with drag: as tau -> inf the drag's motion and work vanish like
    1/tau (W_drag ~ 2 E_kin t / tau), and the drag-free kernel is that limit."""
    chain = sim.paper_chain("R1", 20)
    law = REALISTIC[name]
    free = sim.simulate(chain, 1e-3, dissipation=law)
    assert free.dissipation.drag_tau is None
    for tau, tol in ((1e3, 1e-6), (1e6, 1e-9)):
        weak = sim.simulate(chain, 1e-3, dissipation=D(law.law, **law.parameters, drag_tau=tau))
        np.testing.assert_allclose(weak.v, free.v, rtol=0, atol=tol * 0.94)
        extra = (weak.dissipated_energy() - free.dissipated_energy())[-1] / free.total_energy()[0]
        assert 0 < extra < 4 * 1e-3 / tau  # 2 t / tau times the kinetic share (< 1), plus the motion's change


def test_rescale_refuses_every_dissipative_result():
    for law in REALISTIC.values():
        res = sim.simulate(sim.paper_chain("AR1", 4), 1e-4, dissipation=law)
        with pytest.raises(ValueError, match="dissipative"):
            res.rescale(0.5)
    assert np.all(sim.simulate(sim.paper_chain("AR1", 4), 1e-4).dissipated_energy() == 0)


# ----------------------------------------------------------------------------- HDF5
@pytest.mark.parametrize("name", list(REALISTIC))
def test_hdf5_round_trip_of_the_law(name, tmp_path):
    law = REALISTIC[name]
    res = sim.simulate(sim.paper_chain("R1", 6), 3e-4, dissipation=law)
    path = tmp_path / "r.h5"
    res.save(path)
    with h5py.File(path, "r") as f:
        assert f["dissipation"].attrs["law"] == (law.law or "")
        assert f["dissipation/work"].shape == (res.n_t,)
    back = sim.load_result(path)
    assert back.dissipation == law
    np.testing.assert_array_equal(back.dissipated_energy(), res.dissipated_energy())
    np.testing.assert_array_equal(back.forces(), res.forces())
    assert back.energy_error() == res.energy_error()
    with pytest.raises(ValueError, match="dissipative"):
        back.rescale(0.5)


def test_hand_built_dissipative_result_has_no_ledger():
    res = sim.simulate(sim.paper_chain("R1", 6), 1e-4, dissipation=REALISTIC["kuwabara-kono"])
    bare = sim.Result(res.t, res.u, res.v, res.striker_u, res.striker_v, res.chain, res.striker, dt=res.dt,
                      method=res.method, sample_rate=res.sample_rate, dissipation=res.dissipation)
    with pytest.raises(ValueError, match="no recorded dissipated work"):
        bare.dissipated_energy()
    np.testing.assert_array_equal(bare.forces(), res.forces())


# ----------------------------------------------------------------------------- the spec and bad input
def test_dissipation_spec():
    d = D("power", gamma=5, p=1.75, drag_tau=0.02)
    assert d.parameters == {"gamma": 5.0, "p": 1.75, "drag_tau": 0.02} and not d.lossless
    assert sim.LAWS["power"] == (("gamma", "N (s/m)^p"), ("p", "dimensionless"))
    assert set(sim.LAWS) == {"dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic"}
    assert D("dashpot", c=0.0).lossless and D(None, drag_tau=float("inf")).lossless
    assert not D(None, drag_tau=1.0).lossless and D(None).parameters == {}
    assert D.parse("kuwabara-kono:A=1.05e-7") == D("kuwabara-kono", A=1.05e-7)
    assert D.parse("power:gamma=5,p=1.75", drag_tau=0.1) == D("power", gamma=5.0, p=1.75, drag_tau=0.1)
    assert D.parse("none", drag_tau=0.1) == D(None, drag_tau=0.1)
    for law in REALISTIC.values():
        assert D.parse(law.spec) == law
    assert "A=1.05e-07 s" in D("kuwabara-kono", A=1.05e-7).describe()
    assert repr(d) == "Dissipation('power', gamma=5.0, p=1.75, drag_tau=0.02)" and eval(repr(d), {"Dissipation": D}) == d
    with pytest.raises(Exception):
        d.law = "dashpot"  # frozen


@pytest.mark.parametrize("make, match", [
    (lambda: D("viscous", c=1.0), r"Unknown dissipation law: 'viscous'; use one of 'dashpot', 'kuwabara-kono'"),
    (lambda: D("dashpot"), r"c missing; law 'dashpot' takes c \(N s/m\)"),
    (lambda: D("power", gamma=1.0), r"p missing; law 'power' takes gamma \(N \(s/m\)\^p\), p"),
    (lambda: D("dashpot", c=1.0, A=1e-7), r"A given, but law 'dashpot' takes c"),
    (lambda: D(None, c=1.0), r"c given, but law None \(drag only\) takes no contact coefficient"),
    (lambda: D("dashpot", c=-1.0), r"c=-1.0 N s/m; need >= 0"),
    (lambda: D("hysteretic", eps=0.0), r"eps=0.0; need 0 < eps <= 1"),
    (lambda: D("hysteretic", eps=1.5), r"need 0 < eps <= 1"),
    (lambda: D("power", gamma=1.0, p=0.0), r"p=0.0; need p > 0"),
    (lambda: D("kuwabara-kono", A="x"), r"A='x' is not a number \(s\)"),
    (lambda: D("kuwabara-kono", A=float("nan")), r"need a finite value"),
    (lambda: D(None, drag_tau=0.0), r"drag_tau=0.0 s; need > 0"),
    (lambda: D.parse("kuwabara-kono:A"), r"'A' is not NAME=VALUE; expected LAW:NAME=VALUE"),
    (lambda: D.parse("dashpot:k=3"), r"unknown coefficient k"),
])
def test_bad_dissipation(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("kw, match", [
    (dict(damping=1.0, dissipation=D("dashpot", c=1.0)), "damping .* or dissipation, not both"),
    (dict(dissipation=D("hunt-crossley", alpha=0.01), method="rkn4"), "only implemented for method='rk4'"),
    (dict(dissipation="dashpot"), "dissipation must be a sim.Dissipation"),
])
def test_simulate_refuses(kw, match):
    with pytest.raises(ValueError, match=match):
        sim.simulate(sim.paper_chain("R1", 4), 1e-4, **kw)


def test_restitution_refuses():
    law = D("dashpot", c=1.0)
    with pytest.raises(ValueError, match="Unknown material: 'brass'"):
        sim.restitution(law, 0.5, r1=R_H, material="brass")
    with pytest.raises(ValueError, match="need finite impact speeds > 0"):
        sim.restitution(law, [0.5, -1.0], r1=R_H)
    with pytest.raises(ValueError, match="must be a sim.Dissipation"):
        sim.restitution("dashpot", 0.5, r1=R_H)
