"""The dissipative laws a fit can use, and the one place the fit calls the simulator.

``sim.Dissipation`` (the dissipative contact laws of issue 18, section 1) is used when the simulator
provides it; without it only the dashpot law is available, through ``sim.simulate(..., damping=c)``
(the same force, ``beta d^1.5 + c d'``, clipped at zero). :func:`simulate` is the adapter: the rest of
:mod:`ldvkit.fit` never calls ``sim.simulate`` directly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import sim

__all__ = ["LAW_NAMES", "LawParam", "law_params", "available_laws", "simulate", "restitution", "DRAG"]

#: Every law ``ldvkit fit --law`` names (``all`` fits those :func:`available_laws` returns).
LAW_NAMES = ("dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic")


@dataclass(frozen=True)
class LawParam:
    """One coefficient of a law: its name (as ``sim.Dissipation`` takes it), unit, starting value, bounds
    and the value at which the law is lossless."""

    name: str
    unit: str
    start: float
    lo: float
    hi: float
    lossless: float


# Starting values give e = 0.99 for two heavy chrome-steel beads at 0.94 m/s
# (/work/shared/physics/dissipation.md: c = 4.449, alpha = 0.01075, gamma = 5.207 at p = 1.75, eps = 0.9801;
# Kuwabara-Kono A = 0.01 / (C_1/2 1.5 beta/mu (mu/beta)^(3/5) v^(1/5)) = 1.05e-7 s).
_PARAMS = {
    "dashpot": (LawParam("c", "N s/m", 4.449, 0.0, math.inf, 0.0),),
    "kuwabara-kono": (LawParam("A", "s", 1.05e-7, 0.0, math.inf, 0.0),),
    "hunt-crossley": (LawParam("alpha", "s/m", 0.01075, 0.0, math.inf, 0.0),),
    "power": (LawParam("gamma", "N (s/m)^p", 5.207, 0.0, math.inf, 0.0),
              LawParam("p", "dimensionless", 1.75, 0.5, 3.0, 1.75)),
    "hysteretic": (LawParam("eps", "dimensionless", 0.9801, 0.5, 1.0, 1.0),),
}

#: On-site drag as a fit parameter: its rate 1/tau (1/s), lossless at 0 (tau itself would be infinite).
DRAG = LawParam("drag_rate", "1/s", 10.0, 0.0, math.inf, 0.0)


def _has_dissipation() -> bool:
    return hasattr(sim, "Dissipation")


def available_laws() -> tuple:
    """The laws this simulator can integrate: all of :data:`LAW_NAMES` with ``sim.Dissipation``, else the
    dashpot only."""
    return LAW_NAMES if _has_dissipation() else ("dashpot",)


def law_params(law: str) -> tuple:
    """The :class:`LawParam` of each coefficient of ``law``.

    Raises
    ------
    ValueError
        An unknown law (the valid ones named), or one this simulator cannot integrate.
    """
    if law not in _PARAMS:
        raise ValueError(f"Unknown law: {law!r}; use one of {', '.join(LAW_NAMES)} or all")
    if law not in available_laws():
        raise ValueError(f"law {law!r} needs sim.Dissipation (the dissipative contact laws), which this sim lacks; "
                         f"available: {', '.join(available_laws())}")
    return _PARAMS[law]


def _dissipation_kwargs(law, coeffs, drag_rate):
    """``sim.simulate`` keyword arguments for ``law`` with ``coeffs`` (name -> value) and on-site drag."""
    drag = drag_rate is not None and drag_rate > 0
    lossless = law is None or all(coeffs[p.name] == p.lossless for p in _PARAMS[law] if p.name != "p")
    if lossless and not drag:
        return {}
    if _has_dissipation():
        kw = {} if lossless else dict(coeffs)
        return {"dissipation": sim.Dissipation(None if lossless else law, **kw,
                                               drag_tau=1.0 / drag_rate if drag else None)}
    if drag or law != "dashpot":
        raise ValueError(f"law {law!r}{' with drag' if drag else ''} needs sim.Dissipation, which this sim lacks")
    return {"damping": float(coeffs["c"])}


def simulate(chain, striker_radius_m, v0, t_end, *, law=None, coeffs=None, drag_rate=None, sample_rate=5e6,
             dt=1e-7):
    """Simulate ``chain`` struck at ``v0`` with a dissipative law (the fit's only call of the simulator).

    Parameters
    ----------
    chain : sim.Chain
    striker_radius_m : float, m
    v0 : float, m/s
    t_end : float, s
    law : str or None
        One of :data:`LAW_NAMES`; None: lossless (or drag only).
    coeffs : dict, optional
        The law's coefficients by name (:func:`law_params`).
    drag_rate : float, 1/s, optional
        On-site drag ``-m v rate`` (``rate = 1/tau``).
    sample_rate : float, Hz
    dt : float, s
        Integration step, at most 1/50 of the shortest contact time (reduced here when needed).

    Returns
    -------
    sim.Result
    """
    striker = sim.Striker(velocity=float(v0), radius=float(striker_radius_m))
    dt = min(float(dt), 0.9 * sim.DT_FRACTION * sim.contact_time(chain, striker.resolved(chain)))
    kw = _dissipation_kwargs(law, coeffs or {}, drag_rate)
    return sim.simulate(chain, float(t_end), striker, dt=dt, sample_rate=float(sample_rate), **kw)


def restitution(law, coeffs, v, *, radius_m, material):
    """Coefficient of restitution of two equal spheres colliding at relative speed ``v`` under ``law``.

    ``sim.restitution`` where the simulator has it; otherwise (the dashpot through ``damping=``) simulated here:
    a one-bead chain without walls struck by an identical sphere, ``e = (v_2 - v_1) / v`` once the contact opened.

    Parameters
    ----------
    law : str
    coeffs : dict
    v : array_like, m/s
    radius_m : float, m
    material : sim.Material

    Returns
    -------
    ndarray
        ``e(v)``, dimensionless.
    """
    v = np.atleast_1d(np.asarray(v, dtype=float))
    if _has_dissipation() and hasattr(sim, "restitution"):
        return np.atleast_1d(np.asarray(sim.restitution(sim.Dissipation(law, **coeffs), v, r1=radius_m, r2=radius_m,
                                                        material=material), dtype=float))
    chain = sim.Chain(np.array([radius_m]), material=material, wall_left=False, wall_right=False)
    out = []
    for vi in v:
        tc = 2.0 * sim.contact_time(chain, sim.Striker(velocity=vi).resolved(chain))
        res = simulate(chain, radius_m, vi, 3.0 * tc, law=law, coeffs=coeffs, sample_rate=1e7, dt=min(tc / 1000, 1e-7))
        out.append((res.v[0, -1] - res.striker_v[-1]) / vi)
    return np.array(out)
