"""Per-particle and leading-pulse energy against hand-computed answers."""
import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

import sim
from ldvkit import SurfaceMap
from ldvkit.analysis import displacement, leading_pulse_energy, particle_energy

M = 0.028          # bead mass, kg
M0 = 0.05          # striker mass, kg
V0 = 0.9


def _map(v, t, *, beta=None, v0=V0, stitching="rescaled", striker_v=None, masses=None):
    v = np.asarray(v, dtype=float)
    if v.ndim == 2:
        v = v[None]
    n_rep, n_p, _ = v.shape
    masses = np.full(n_p, M) if masses is None else masses
    sv = np.full((n_rep, n_p), v0) if striker_v is None else striker_v
    return SurfaceMap(t, np.arange(1, n_p + 1), v, np.arange(n_p) * 0.019, masses, np.ones(n_p, bool), sv, v0,
                      striker_mass_kg=M0, bead_beta=beta, stitching=stitching)


def test_displacement_from_rest_at_impact():
    t = np.arange(-20, 81) * 1e-6
    v = np.where(t >= 0, 0.5, 0.0) + np.where(t < 0, 1e-3 * np.sin(1e6 * t), 0.0)   # pre-impact noise
    u = displacement(_map(v[None], t))[0, 0]
    np.testing.assert_allclose(u[t <= 0], 0.0)
    np.testing.assert_allclose(u[t >= 0], 0.5 * t[t >= 0], atol=1e-15)   # trapezoid is exact for linear u
    # second order: u = sin(w t) / w from v = cos(w t); error ~ dt^2 w / 12 * |sin|
    t = np.arange(0, 2001) * 1e-6
    w = 2 * np.pi * 2e3
    u = displacement(_map(np.cos(w * t)[None], t))[0, 0]
    err = np.max(np.abs(u - np.sin(w * t) / w))
    assert err < 1.1 * (1e-6) ** 2 * w / 12 * 1.0 and err > 0.5 * (1e-6) ** 2 * w / 12


def test_two_bead_contact_energy():
    # bead 1 moves at c, bead 2 rests: compression c t, E = 1/2 M c^2 + 1/5 beta (c t)^{5/2} and 1/5 beta (c t)^{5/2}
    beta = 1e10
    t = np.linspace(0, 20e-6, 21)
    c = 0.3
    v = np.stack([np.full(t.size, c), np.zeros(t.size)])
    E = particle_energy(_map(v, t, beta=[beta]))[0]
    half = 0.2 * beta * (c * t) ** 2.5
    np.testing.assert_allclose(E[0], 0.5 * M * c * c + half, rtol=1e-9)
    np.testing.assert_allclose(E[1], half, rtol=1e-9, atol=1e-20)
    np.testing.assert_allclose(particle_energy(_map(v, t, beta=[beta]), kinetic_only=True)[0, 0], 0.5 * M * c * c)
    # tension is not a contact: separating beads carry no potential
    E = particle_energy(_map(-v, t, beta=[beta]))[0]
    np.testing.assert_allclose(E[1], 0.0)


def test_wall_and_striker_contacts_on_a_short_simulation():
    # a 6-bead chain with a wall: every contact of Result.particle_energy(), striker and wall included
    res = sim.simulate(sim.paper_chain("R1", n_beads=6), 1.2e-3, striker=sim.Striker(velocity=V0))
    m = SurfaceMap.from_result(res)
    E = particle_energy(m)[0]
    Er = res.particle_energy()
    E0 = m.E0_J
    assert np.max(np.abs(E - Er)) < 2e-3 * E0
    # the wall bead's potential matters here (the pulse reflects inside 1.2 ms)
    assert np.max(np.abs(particle_energy(m, kinetic_only=True)[0, -1] - Er[-1])) > 0.05 * E0
    # a map without bead 1 reconstructs bead 2's left contact from Newton's law
    sub = SurfaceMap.from_result(res, particles=[2, 3, 4, 5, 6])
    assert np.max(np.abs(particle_energy(sub)[0] - Er[1:])) < 2e-3 * E0


def _spike_map(n_p=30, n_t=40, amps=(1.0,), tail=3.0, **kw):
    """A pulse one particle wide moving one particle per sample, a 3x larger 'tail' 10 particles behind."""
    t = np.arange(n_t) * 1e-6
    v = np.zeros((len(amps), n_p, n_t))
    for r, a in enumerate(amps):
        for i in range(n_t):
            if i < n_p:
                v[r, i, i] = a * V0
            if 0 <= i - 10 < n_p:
                v[r, i - 10, i] = tail * a * V0
    return _map(v, t, **kw), t


def test_leading_pulse_energy_follows_the_front_not_the_largest_energy():
    m, t = _spike_map(amps=(1.0, 0.5))
    ec = leading_pulse_energy(m, kinetic_only=True)
    E0 = 0.5 * M0 * V0 ** 2
    # front particle i at time i: window 7 holds only the front spike (the tail is 10 behind)
    i = 15
    np.testing.assert_allclose(ec.curves[:, i], [0.5 * M * V0 ** 2 / E0, 0.5 * M * (0.5 * V0) ** 2 / E0])
    assert ec.centre[0, i] == i + 1
    assert ec.mean[i] == pytest.approx(np.mean(ec.curves[:, i]))
    assert ec.std[i] == pytest.approx(np.std(ec.curves[:, i], ddof=1))
    assert ec.n[i] == 2
    # stops once the window reaches the last particle (30): centre + 3 >= 30
    last = np.flatnonzero(np.isfinite(ec.mean))[-1]
    assert ec.centre[0, last] == 26 and np.all(np.isnan(ec.mean[last + 1:])) and np.all(ec.n[last + 1:] == 0)
    # with a window of 21 the tail enters the sum
    e21 = leading_pulse_energy(m, kinetic_only=True, n_particles=21)
    with pytest.deprecated_call(match=r"use leading_pulse_energy\(n_particles=\.\.\.\)"):
        assert leading_pulse_energy(m, kinetic_only=True, window=21).n_particles == 21
    with pytest.deprecated_call(match=r"EnergyCurve\.window is deprecated .* use EnergyCurve\.n_particles"):
        assert e21.window == 21
    assert e21.curves[0, 15] == pytest.approx((1 + 9) * 0.5 * M * V0 ** 2 / E0)


def test_leading_pulse_energy_missing_trace_and_raw_normalization():
    m, t = _spike_map(amps=(1.0, 1.0))
    m.v[1, 14] = np.nan
    ec = leading_pulse_energy(m, kinetic_only=True)
    assert ec.n[15] == 1 and ec.n[25] == 2          # the window at 16 holds particle 15 (missing in rep 2)
    # raw map: each shot's energy divided by its own E0
    sv = np.full((2, 30), V0)
    sv[1] = 2 * V0
    m, _ = _spike_map(amps=(1.0, 1.0), stitching="raw", striker_v=sv)
    ec = leading_pulse_energy(m, kinetic_only=True)
    np.testing.assert_allclose(ec.curves[:, 15], [M / M0, M / M0 / 4])
    sv[1, 5] = np.nan
    m, _ = _spike_map(amps=(1.0, 1.0), stitching="raw", striker_v=sv)
    with pytest.warns(RuntimeWarning, match="no striker velocity"):
        leading_pulse_energy(m, kinetic_only=True)


def test_bootstrap_interval_and_summary_dict():
    m, t = _spike_map(amps=(1.0, 0.8, 0.9, 1.1, 0.95))
    ec = leading_pulse_energy(m, kinetic_only=True, ci=0.9, n_boot=500, seed=1)
    ok = np.isfinite(ec.mean)
    assert np.all(ec.ci_low[ok] <= ec.mean[ok]) and np.all(ec.mean[ok] <= ec.ci_high[ok])
    assert np.all(ec.ci_high[ok] - ec.ci_low[ok] > 0)
    # identical repetitions: a zero-width interval
    m, t = _spike_map(amps=(1.0, 1.0, 1.0))
    ec = leading_pulse_energy(m, kinetic_only=True, ci=0.95, seed=2)
    np.testing.assert_allclose(ec.ci_low[ok], ec.mean[ok])
    d = ec.to_dict()
    assert set(d) == {"t_s", "mean", "std", "n"} and len(d["t_s"]) == t.size
    json.dumps(d)                                          # NaN became None
    assert d["mean"][-1] is None and d["n"][15] == 3


def test_leading_pulse_energy_errors():
    m, t = _spike_map()
    for w in (6, 0, 31):
        with pytest.raises(ValueError, match="window"):
            leading_pulse_energy(m, n_particles=w)
    with pytest.raises(ValueError, match="ci="):
        leading_pulse_energy(m, ci=95)
    with pytest.raises(ValueError, match="consecutive"):
        leading_pulse_energy(m.select(particles=[1, 2, 3, 4, 5, 6, 7, 9, 10]))
    m.striker_mass_kg = None
    with pytest.raises(ValueError, match="pass E0_J"):
        leading_pulse_energy(m)
    assert np.nanmax(leading_pulse_energy(m, E0_J=1.0, kinetic_only=True).mean) == pytest.approx(0.5 * M * V0 ** 2)


def test_noise_floor_keeps_the_tracker_off_pre_pulse_noise():
    # measured-like map: pre-impact samples; noise ahead of a weak pulse must not become "the front"
    rng = np.random.default_rng(7)
    n_p, n_t = 30, 60
    t = (np.arange(n_t) - 20) * 1e-6
    v = rng.normal(scale=0.01, size=(1, n_p, n_t))
    for i in range(20, n_t):
        if i - 20 < n_p:
            v[0, i - 20, i] += 0.5
    m = _map(v, t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ec = leading_pulse_energy(m, kinetic_only=True, fraction=0.01)
    ok = np.isfinite(ec.centre[0])
    np.testing.assert_array_equal(ec.centre[0, ok], np.arange(n_t)[ok] - 20 + 1)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(1, 30)),
              elements=st.floats(-1, 1, allow_nan=False, allow_subnormal=False)))
def test_leading_peak_is_monotone_and_a_local_maximum_where_it_moves(v):
    from ldvkit.analysis import leading_peak
    idx = leading_peak(v, fraction=0.3)
    assert idx.shape == (v.shape[1],)
    assert np.all(np.diff(idx) >= 0) and idx.min() >= -1 and idx.max() < v.shape[0]
    pad = np.pad(v, ((1, 1), (0, 0)), constant_values=-np.inf)
    for i in np.flatnonzero(np.diff(np.r_[-1, idx]) > 0):   # the front moved: a genuine candidate there
        j = idx[i]
        assert v[j, i] > 0 and v[j, i] >= pad[j, i] and v[j, i] >= pad[j + 2, i]
        assert v[j, i] > 0.3 * v[:, i].max()


def test_pulse_energy_at_sums_the_window_centred_on_p():
    """The leading-pulse energy at particle P (the sweep's E_lead_p{P}): n_particles energies centred on P."""
    from ldvkit.analysis import pulse_energy_at
    E = np.arange(1.0, 21.0)[:, None] * np.array([1.0, 10.0])             # (20 particles, 2 times)
    assert np.array_equal(pulse_energy_at(E, 10), E[6:13].sum(axis=0))     # particles 7..13
    assert np.array_equal(pulse_energy_at(E, 10, n_particles=9), E[5:14].sum(axis=0))
    assert float(pulse_energy_at(E[:, 0], 4)) == 1 + 2 + 3 + 4 + 5 + 6 + 7
    with pytest.raises(ValueError, match="does not fit"):
        pulse_energy_at(E, 3)
    with pytest.raises(ValueError, match="odd"):
        pulse_energy_at(E, 10, n_particles=8)
