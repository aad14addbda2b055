"""The one first passage, peak vertex and arrival-speed fit (analysis._passage) against synthetic truth."""
import numpy as np
import pytest

from ldvkit import SurfaceMap, analysis
from ldvkit.analysis import arrival_speed, first_passage, parabolic_vertex

V_TRUE, SIGMA, DT = 480.0, 2.3e-5, 1e-6


def _gaussian_pulse(n_p=40, n_t=3000, spacing=0.0181):
    x = np.arange(n_p) * spacing
    t = np.arange(n_t) * DT
    v = 0.2 * np.exp(-((t[None, :] - x[:, None] / V_TRUE - 1e-4) / SIGMA) ** 2)
    return x, t, v


@pytest.mark.parametrize("x0", [-0.5, -0.13, 0.0, 0.31, 0.5])
def test_parabolic_vertex_is_exact_on_a_parabola(x0):
    f = lambda x: 3.0 - 2.0 * (x - x0) ** 2      # noqa: E731
    off, val = parabolic_vertex(f(-1.0), f(0.0), f(1.0))
    assert off == pytest.approx(x0, abs=1e-14) and val == pytest.approx(3.0, abs=1e-14)
    assert parabolic_vertex(1.0, 0.5, 1.0) == (0.0, 0.5)          # not a maximum: no offset


def test_first_passage_times_a_known_pulse():
    x, t, v = _gaussian_pulse()
    fp = first_passage(v, t)
    truth = x / V_TRUE + 1e-4
    # a parabola through 3 samples of a Gaussian 23 samples wide: peak time to ~1e-3 of a sample
    assert np.allclose(fp.peak_s, truth, atol=2e-3 * DT)
    assert np.allclose(fp.peak, 0.2, rtol=1e-3)
    # the half-maximum crossing, interpolated linearly: sigma sqrt(ln 2) before the peak, to ~1 % of a sample
    assert np.allclose(fp.half_max_s, truth - SIGMA * np.sqrt(np.log(2)), atol=1e-2 * DT)
    assert np.all(fp.index >= 0) and np.all(fp.start < fp.stop)
    for rule in ("half_max", "peak"):
        V, se = arrival_speed(x, fp.arrival_s(rule))
        assert V == pytest.approx(V_TRUE, rel=1e-5) and se < 1e-3 * V_TRUE
    with pytest.raises(ValueError, match="arrival"):
        fp.arrival_s("onset")


def test_track_pulse_is_first_passage_per_repetition():
    x, t, v = _gaussian_pulse(n_p=20, n_t=1500)
    v2 = np.stack([v, np.roll(v, 7, axis=1)])
    m = SurfaceMap(t, np.arange(1, 21), v2, x, np.ones(20), np.ones((20,), bool), 1.0, 1.0)
    for rule in ("half_max", "peak"):
        tr = analysis.track_pulse(m, arrival=rule)
        for r in range(2):
            fp = first_passage(v2[r], t, dt=m.dt)
            assert np.array_equal(tr.arrival_s[r], fp.arrival_s(rule))
            assert np.array_equal(tr.peak_velocity_m_s[r], fp.peak)
    ps = analysis.pulse_speed(m)
    assert ps.pulse_speed_m_s == arrival_speed(x, ps.track.mean_arrival_s())[0]


def test_arrival_speed_refuses_what_it_cannot_fit():
    x = np.arange(5) * 0.02
    assert np.isnan(arrival_speed(x[:2], x[:2] / 500)[0])            # fewer than 3 arrivals
    assert np.isnan(arrival_speed(x, np.full(5, 1e-3))[0])            # no spread in time
    assert np.isnan(arrival_speed(x, -x / 500)[0])                    # moving backwards
    t = x / 500 + np.array([0, 1, -1, 1, 0]) * 1e-7
    V, se = arrival_speed(x, np.where(np.arange(5) == 2, np.nan, t))  # NaN arrivals left out
    assert 495 < V < 505 and se > 0
