"""The exact Hertz self-similarity of undamped chains: one law, written once.

A Hertzian chain struck at velocity v0 (no damping, no gaps, no precompression) is self-similar
(DESIGN.md, "Physics"): with ``s = v0_new / v0_old``,

    t -> t s^(-1/5),   u -> u s^(4/5),   v -> v s,   F -> F s^(6/5),   E -> E s^2.

Every place that rescales (``Result.rescale``, the synthetic experiment, alignment and stitching in
``ldvkit``) calls :func:`hertz_factors` so the exponents live here only.
"""
from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["HertzFactors", "hertz_factors", "T_EXPONENT", "U_EXPONENT", "V_EXPONENT", "F_EXPONENT"]

T_EXPONENT = -0.2   # time
U_EXPONENT = 0.8    # displacement
V_EXPONENT = 1.0    # velocity
F_EXPONENT = 1.2    # contact force


class HertzFactors(NamedTuple):
    """Multiplicative factors that map a field at velocity ``v_from`` onto ``v_to``.

    Attributes
    ----------
    s : float
        Velocity ratio ``v_to / v_from``.
    t, u, v, F, E : float
        Factors for time, displacement, velocity, contact force and energy.
    """

    s: float
    t: float
    u: float
    v: float
    F: float
    E: float


def hertz_factors(v_to, v_from) -> HertzFactors:
    """Hertz rescaling factors from impact velocity `v_from` to `v_to`.

    Parameters
    ----------
    v_to, v_from : float, m/s
        Target and source impact velocities (finite, > 0).

    Returns
    -------
    HertzFactors
        ``(s, t, u, v, F, E)``: a field ``(t, u, v, F)`` simulated at `v_from` is, at `v_to`,
        ``(t * f.t, u * f.u, v * f.v, F * f.F)``.

    Raises
    ------
    ValueError
        If either velocity is not a finite positive number.

    Examples
    --------
    >>> f = hertz_factors(2.0, 1.0)
    >>> round(f.t, 6), round(f.u, 6), f.v, round(f.F, 6)
    (0.870551, 1.741101, 2.0, 2.297397)
    >>> round(f.u / f.t, 12) == round(f.v, 12)     # v = du/dt is consistent
    True
    """
    for name, val in (("v_to", v_to), ("v_from", v_from)):
        try:
            x = float(val)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}={val!r} m/s is not a number") from e
        if not (math.isfinite(x) and x > 0):
            raise ValueError(f"{name}={val!r} m/s; need a finite velocity > 0")
    s = float(v_to) / float(v_from)
    return HertzFactors(s=s, t=s ** T_EXPONENT, u=s ** U_EXPONENT, v=s ** V_EXPONENT, F=s ** F_EXPONENT,
                        E=s * s)
