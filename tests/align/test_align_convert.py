"""ldvkit.align.convert: one shot's conversion to velocity and its alignment on a grid."""
import math

import numpy as np
import pytest

from ldvkit import align

from _align_shots import DT, make_shot


def test_to_velocity_scale_and_cosine_logged():
    shot = make_shot(ldv=lambda t: np.where(t > 0, 1.0, 0.0))
    align.to_velocity(shot, scale_m_s_per_V=0.125, angle_deg=60.0)
    assert shot.units["ldv"] == "m/s"
    assert shot.ldv.max() == pytest.approx(0.125 / math.cos(math.radians(60)))
    assert any("decoder scale" in m for m in shot.meta.processing)
    assert any("cos(60 deg)" in m for m in shot.meta.processing)
    again = make_shot(ldv=lambda t: np.ones_like(t))
    again.units["ldv"] = "m/s"
    align.to_velocity(again, angle_deg=0.0)
    assert np.allclose(again.ldv, 1.0)
    bad = make_shot()
    bad.units["ldv"] = "A"
    with pytest.raises(ValueError, match="unit 'A'"):
        align.to_velocity(bad)


def test_align_shot_puts_impact_at_zero_and_removes_delay():
    t0, delay = -4.63e-6, 2.1e-6
    pulse = lambda t: np.exp(-0.5 * ((t - t0 - delay - 30e-6) / 6e-6) ** 2)     # noqa: E731
    shot = make_shot(t0, ldv=pulse)
    shot.units["ldv"] = "m/s"
    grid = np.arange(-50, 200) * DT
    align.align_shot(shot, t0, grid, delay_s=delay)
    assert np.array_equal(shot.time, grid)
    assert np.max(np.abs(shot.ldv - np.exp(-0.5 * ((grid - 30e-6) / 6e-6) ** 2))) < 1e-4
    assert "decoder delay" in shot.meta.processing[-1]
