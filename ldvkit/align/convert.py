"""One shot: conversion to particle velocity and alignment onto a common grid (t = 0 at the impact).

:func:`to_velocity` applies the decoder scale and the beam-angle cosine correction,
:func:`remove_baseline` the pre-impact mean, :func:`align_shot` puts the shot on a grid by
band-limited interpolation (:func:`~ldvkit.align.bandlimited.resample`), removing the decoder
delay.  :func:`hertz_scales` and :func:`aligned_trace` give the Hertz-rescaled LDV trace of a shot
(the law is :func:`sim.hertz_factors`), the one trace both the repetition cross-check and
:func:`ldvkit.stitch.stitch` use.
"""
from __future__ import annotations

import math

import numpy as np

import sim

from .._stats import grid_step
from ..shot import Shot
from .bandlimited import HALF_WIDTH, resample

__all__ = ["to_velocity", "remove_baseline", "align_shot", "aligned_message", "hertz_scales", "aligned_trace"]


_VOLT_UNITS = {"V": 1.0, "mV": 1e-3}
_VEL_UNITS = {"m/s": 1.0, "mm/s": 1e-3}


def to_velocity(shot: Shot, *, scale_m_s_per_V: float | None = None, angle_deg: float | None = None) -> Shot:
    """Convert the LDV channel to particle velocity along the chain, in place.

    Two steps, each logged: the decoder scale (V -> m/s along the beam; skipped for a channel already
    in m/s), then the beam-angle cosine correction (velocity = measured / cos(angle)).

    Parameters
    ----------
    shot : Shot
        Modified in place; its LDV channel becomes m/s.
    scale_m_s_per_V : float, optional, (m/s)/V
        Decoder sensitivity (default ``shot.meta.scale_m_s_per_V``).
    angle_deg : float, optional, degrees
        Beam angle to the chain axis (default ``shot.meta.angle_deg``), 0 <= angle < 90.

    Returns
    -------
    Shot
        ``shot`` itself.

    Raises
    ------
    ValueError
        When the scale or angle is unknown or invalid, or the LDV unit is not V, mV, m/s or mm/s.
    """
    name = shot.meta.ldv_channel
    data = shot.ldv
    unit = shot.units.get(name, "V")
    scale = shot.meta.scale_m_s_per_V if scale_m_s_per_V is None else scale_m_s_per_V
    angle = shot.meta.angle_deg if angle_deg is None else angle_deg
    if angle is None or not (0.0 <= float(angle) < 90.0):
        raise ValueError(f"{shot.label}: beam angle {angle!r} deg: expected 0 <= angle < 90 "
                         f"(set [ldv] angle_deg or the file's angle_deg)")
    if unit in _VOLT_UNITS:
        if scale is None or not (math.isfinite(float(scale)) and float(scale) > 0):
            raise ValueError(f"{shot.label}: decoder scale {scale!r} (m/s)/V: expected a positive number "
                             f"(set [ldv] scale_m_s_per_V or the file's scale_m_s_per_V)")
        factor = _VOLT_UNITS[unit] * float(scale)
        v = data * factor
        step1 = f"LDV {name}: decoder scale x {float(scale):.6g} (m/s)/V ({unit} -> m/s along the beam)"
    elif unit in _VEL_UNITS:
        v = data * _VEL_UNITS[unit]
        step1 = f"LDV {name}: already a velocity ({unit}), no decoder scale"
    else:
        raise ValueError(f"{shot.label}: LDV channel {name!r} has unit {unit!r}; expected one of "
                         f"{sorted(_VOLT_UNITS) + sorted(_VEL_UNITS)}")
    c = math.cos(math.radians(float(angle)))
    v = v / c
    shot.channels[name] = v
    shot.units[name] = "m/s"
    shot.log(step1)
    shot.log(f"LDV {name}: cosine correction / cos({float(angle):.6g} deg) = x {1.0 / c:.6g} "
             f"(beam -> chain axis)")
    return shot


def remove_baseline(shot: Shot, t_end: float, *, t_start: float | None = None, channel: str | None = None) -> Shot:
    """Subtract the mean of a channel over ``[t_start, t_end)`` (own time axis), in place.

    Parameters
    ----------
    shot : Shot
    t_end : float, s
        End of the baseline window (before the impact).
    t_start : float, optional, s
        Start of the window (default the record's start).
    channel : str, optional
        Default the LDV channel.

    Returns
    -------
    Shot
        ``shot`` itself.

    Raises
    ------
    ValueError
        When the window holds fewer than 2 finite samples.
    """
    name = shot.meta.ldv_channel if channel is None else channel
    data = shot.channel(name, "baseline")
    t = shot.time
    lo = t[0] if t_start is None else t_start
    sel = (t >= lo) & (t < t_end)
    vals = data[sel]
    vals = vals[np.isfinite(vals)]
    if vals.size < 2:
        raise ValueError(f"{shot.label}: baseline window [{lo:.6g}, {t_end:.6g}) s holds {vals.size} finite "
                         f"samples; need at least 2 before the impact")
    mean = float(np.mean(vals))
    shot.channels[name] = data - mean
    shot.log(f"{name}: removed pre-impact baseline {mean:.6g} {shot.units.get(name, '')} "
             f"(mean over {vals.size} samples, t in [{lo:.6g}, {t_end:.6g}) s)")
    return shot



def align_shot(shot: Shot, t_impact: float, t_grid, *, delay_s: float = 0.0, time_scale: float = 1.0,
               amplitude_scale: float = 1.0) -> Shot:
    """Put a shot on a common time grid with t = 0 at its impact, in place.

    The LDV channel is sampled at own-axis times ``t_impact + delay_s + t * time_scale`` (the decoder
    delay removed), other channels at ``t_impact + t * time_scale``, by :func:`resample`.  The LDV
    channel is multiplied by `amplitude_scale` (the Hertz rescaling of :mod:`ldvkit.stitch` uses
    ``time_scale = (v_nom / v0)^(1/5)``, ``amplitude_scale = v_nom / v0``: :func:`hertz_scales`).

    Parameters
    ----------
    shot : Shot
        Modified in place: its time axis becomes `t_grid`.
    t_impact : float, s
        Impact moment on the shot's own axis (:func:`find_impact`).
    t_grid : array_like, s
        Common grid, t = 0 at the impact.
    delay_s : float, s
        Decoder group delay to remove from the LDV channel (``[ldv] delay_s``).
    time_scale, amplitude_scale : float

    Returns
    -------
    Shot
        ``shot`` itself; samples outside the record become NaN.
    """
    t_grid = np.asarray(t_grid, dtype=np.float64)
    t0, dt = shot.t0, shot.sample_interval
    ldv = shot.meta.ldv_channel
    chans = {}
    for name, data in shot.channels.items():
        off = delay_s if name == ldv else 0.0
        val = resample(data, t0, dt, t_impact + off + t_grid * time_scale)
        if name == ldv and amplitude_scale != 1.0:
            val = val * amplitude_scale
        chans[name] = val
    shot.replace_data(t_grid.copy(), chans, dict(shot.units))
    shot.log(aligned_message(t_impact, t_grid, delay_s=delay_s, time_scale=time_scale,
                             amplitude_scale=amplitude_scale))
    return shot


def aligned_message(t_impact: float, t_grid, *, delay_s: float = 0.0, time_scale: float = 1.0,
                    amplitude_scale: float = 1.0) -> str:
    """The processing-log line :func:`align_shot` writes (same arguments, s), without a shot."""
    t_grid = np.asarray(t_grid, dtype=np.float64)
    msg = (f"aligned: t = 0 at the impact {t_impact:.9g} s (own axis); Kaiser-windowed sinc interpolation "
           f"({HALF_WIDTH} taps each side) onto {t_grid.size} samples from {t_grid[0]:.6g} s, dt {grid_step(t_grid):.6g} s")
    if delay_s:
        msg += f"; LDV decoder delay {delay_s:.6g} s removed"
    if time_scale != 1.0 or amplitude_scale != 1.0:
        msg += f"; Hertz rescaling t x {1.0 / time_scale:.6g}, v x {amplitude_scale:.6g}"
    return msg


def hertz_scales(v0, v0_nominal) -> tuple[float, float, bool]:
    """Time and amplitude factors that put a shot struck at `v0` onto the nominal velocity.

    The rescaled trace is ``amplitude * v(t_impact + delay + t * time)``: the exact Hertz
    self-similarity (:func:`sim.hertz_factors` from `v0` to `v0_nominal`), time as
    ``(v_nom / v0)^(1/5)``, velocity as ``v_nom / v0``.

    Parameters
    ----------
    v0 : float or None, m/s
        The shot's impact velocity (None, NaN or <= 0: unknown).
    v0_nominal : float or None, m/s
        The nominal velocity (None or invalid: no rescaling).

    Returns
    -------
    time_scale, amplitude_scale : float
        ``(1.0, 1.0)`` when the shot cannot be rescaled.
    rescaled : bool
        True when both velocities are known (the factors apply).

    Examples
    --------
    >>> ts, amp, ok = hertz_scales(0.90, 0.94)
    >>> round(ts, 6), round(amp, 6), ok
    (1.008735, 1.044444, True)
    >>> hertz_scales(None, 0.94)
    (1.0, 1.0, False)
    """
    def known(v):
        return v is not None and math.isfinite(float(v)) and float(v) > 0
    if not (known(v0) and known(v0_nominal)):
        return 1.0, 1.0, False
    f = sim.hertz_factors(float(v0_nominal), float(v0))
    return 1.0 / f.t, f.v, True


def aligned_trace(ldv, t0: float, dt: float, t_impact: float, t_grid, *, delay_s: float = 0.0,
                  time_scale: float = 1.0, amplitude_scale: float = 1.0, first_sample: int = 0) -> np.ndarray:
    """One LDV trace on the common grid, Hertz-rescaled: ``amplitude * ldv(t_impact + delay + t * time)``.

    Parameters
    ----------
    ldv : ndarray, shape (n,), m/s
        The shot's converted LDV samples on its own axis (``t0 + k dt``).
    t0, dt : float, s
    t_impact : float, s
        Impact moment on the own axis.
    t_grid : array_like, s
        Common grid, t = 0 at the impact.
    delay_s : float, s
        Decoder delay.
    time_scale, amplitude_scale : float
        From :func:`hertz_scales` (1 for the raw trace).
    first_sample : int
        `ldv` starts at sample ``first_sample`` of the record (a cut-out part; see
        :func:`~ldvkit.align.bandlimited.resample`).

    Returns
    -------
    ndarray, float64, shape of `t_grid`
        NaN where the needed times lie outside the record.
    """
    tr = resample(ldv, t0, dt, t_impact + delay_s + np.asarray(t_grid, dtype=np.float64) * time_scale,
                  first_sample=first_sample)
    return tr * amplitude_scale if amplitude_scale != 1.0 else tr
