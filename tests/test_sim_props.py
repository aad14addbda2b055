"""Property tests of sim (hypothesis), use from several processes, and the per-case dt table."""

import concurrent.futures as cf
import multiprocessing as mp

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sim


@settings(max_examples=25, deadline=None)
@given(radii=st.lists(st.floats(4e-3, 12e-3), min_size=1, max_size=6),
       v0=st.floats(0.05, 3.0), wall=st.booleans(), method=st.sampled_from(["rk4", "rkn4"]))
def test_invariants_random_chains(radii, v0, wall, method):
    chain = sim.Chain(radii, wall_right=wall)
    res = sim.simulate(chain, 2e-4, sim.Striker(v0), method=method, dt=5e-8)
    f = res.forces()
    assert f.shape == (chain.n_contacts(res.striker), res.n_t)
    assert np.all(f >= 0)
    assert res.energy_error() < 1e-6
    e = res.particle_energy()
    assert np.all(e >= 0)
    p = res.striker.mass * res.striker_v + chain.masses @ res.v
    if wall:
        touched = np.flatnonzero(f[-1] > 0)
        upto = touched[0] if touched.size else res.n_t
    else:
        upto = res.n_t
    np.testing.assert_allclose(p[:upto], p[0], rtol=1e-11)


@settings(max_examples=15, deadline=None)
@given(v1=st.floats(0.1, 5.0))
def test_rescale_is_exact_on_matching_grid(v1):
    chain = sim.paper_chain("AR2", 8)
    base = sim.simulate(chain, 2e-4, sim.Striker(0.94))
    scaled = base.rescale(v1)
    direct = sim.simulate(chain, scaled.t[-1] * (1 + 1e-12), sim.Striker(v1), dt=scaled.dt,
                          sample_rate=scaled.sample_rate)
    np.testing.assert_allclose(scaled.v, direct.v, atol=1e-9 * v1)


def _worker(case):
    res = sim.simulate(sim.paper_chain(case, 20), 5e-4)
    return case, res.energy_error(), float(res.v[-1].max())


def test_many_processes():
    sim.warmup()  # compile/load the cache once in the parent
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        out = list(pool.map(_worker, ["AR1", "R1", "AR2", "R2"]))
    here = [_worker(c) for c in ["AR1", "R1", "AR2", "R2"]]
    assert out == here


@pytest.mark.parametrize("case, dt", [("AR1", 5e-8), ("R1", 1e-7), ("AR2", 4e-8), ("R2", 5e-8)])
def test_paper_cases_below_1e8(case, dt):
    """The dt per paper case (300 beads, 20 ms, RK4) that brings the energy error below 1e-8."""
    res = sim.simulate(sim.paper_chain(case, 300), 20e-3, sim.Striker(0.94), dt=dt)
    assert res.energy_error() < 1e-8
