"""sim.hertz_factors: the one Hertz rescaling law, checked against a re-simulation."""
import numpy as np
import pytest

import sim


def test_factors_exponents():
    f = sim.hertz_factors(3.0, 1.5)
    assert f.s == 2.0
    np.testing.assert_allclose([f.t, f.u, f.v, f.F, f.E], [2 ** -0.2, 2 ** 0.8, 2.0, 2 ** 1.2, 4.0], rtol=1e-15)
    g = sim.hertz_factors(1.5, 3.0)
    np.testing.assert_allclose([f.t * g.t, f.u * g.u, f.F * g.F], [1.0, 1.0, 1.0], rtol=1e-14)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "x", None])
def test_factors_refuse(bad):
    with pytest.raises(ValueError, match="v_to"):
        sim.hertz_factors(bad, 1.0)


def test_factors_match_resimulation():
    """Force peaks of a chain struck at 2 m/s equal those at 0.5 m/s times F-factor, at t-factor times."""
    chain = sim.paper_chain("R2", n_beads=12)
    a = sim.simulate(chain, t_end=0.3e-3, striker=sim.Striker(velocity=0.5), sample_rate=4e6)
    b = sim.simulate(chain, t_end=0.3e-3 * sim.hertz_factors(2.0, 0.5).t, striker=sim.Striker(velocity=2.0),
                     sample_rate=4e6 / sim.hertz_factors(2.0, 0.5).t)
    f = sim.hertz_factors(2.0, 0.5)
    n = min(a.t.size, b.t.size)
    np.testing.assert_allclose(b.t[:n], a.t[:n] * f.t, rtol=1e-9, atol=1e-15)
    Fa, Fb = a.forces()[..., :n], b.forces()[..., :n]
    scale = np.abs(Fb).max()
    assert np.abs(Fb - Fa * f.F).max() / scale < 1e-6
