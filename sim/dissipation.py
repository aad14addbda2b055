"""Dissipative contact laws and on-site drag: the :class:`Dissipation` spec and binary restitution.

Every law acts only while a contact is closed (compression ``d > 0``), on every contact alike (striker-bead 1,
bead-bead, bead-wall), and the total contact force is clipped at zero (a contact never pulls). ``d'`` is the
compression rate, positive while the bodies approach; ``beta`` the contact's Hertz coefficient (N/m^1.5).

=================  ====================================================  ==========================
law                contact force                                         coefficient(s)
=================  ====================================================  ==========================
``dashpot``        ``beta d^1.5 + c d'``                                 ``c``, N s/m
``kuwabara-kono``  ``beta (d^1.5 + 3/2 A d^0.5 d')`` (Brilliantov form)  ``A``, s
``hunt-crossley``  ``beta d^1.5 (1 + 3/2 alpha d')``                     ``alpha``, s/m
``power``          ``beta d^1.5 + gamma |d'|^p sign(d')``                ``gamma``, N (s/m)^p; ``p``
``hysteretic``     loading ``beta d^1.5``, unloading ``eps beta d^1.5``  ``eps``, dimensionless
=================  ====================================================  ==========================

On-site drag ``-m v / tau`` on every bead (support friction, air; not on the striker) combines with any law
(``drag_tau``, s). In a binary collision ``1 - e`` scales with the impact speed ``v`` as ``v^(-1/5)`` (dashpot),
``v^(1/5)`` (Kuwabara-Kono), ``alpha v`` (Hunt-Crossley, small alpha), ``v^(p - 6/5)`` (power) and not at all
(hysteretic: ``e = sqrt(eps)``); see docs/DESIGN.md, "Dissipation".
"""

from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass, replace

import numpy as np

from . import _laws
from .chain import MATERIALS, Chain, Material, hertz_beta

__all__ = ["Dissipation", "LAWS", "restitution"]

#: Contact laws: name -> ((parameter, unit), ...), in the order :class:`Dissipation` takes them.
LAWS = {
    "dashpot": (("c", "N s/m"),),
    "kuwabara-kono": (("A", "s"),),
    "hunt-crossley": (("alpha", "s/m"),),
    "power": (("gamma", "N (s/m)^p"), ("p", "dimensionless")),
    "hysteretic": (("eps", "dimensionless"),),
}

_CODES = {None: _laws.LAW_NONE, "dashpot": _laws.LAW_DASHPOT, "kuwabara-kono": _laws.LAW_KK,
          "hunt-crossley": _laws.LAW_HC, "power": _laws.LAW_POWER, "hysteretic": _laws.LAW_HYSTERETIC}
_COEFFS = ("c", "A", "alpha", "gamma", "p", "eps")


@dataclass(frozen=True, repr=False)
class Dissipation:
    """A dissipative contact law with its coefficients, and optional on-site drag.

    Parameters
    ----------
    law : {"dashpot", "kuwabara-kono", "hunt-crossley", "power", "hysteretic"} or None
        The contact law (module docstring); None: elastic Hertz contacts (drag only, or lossless).
    c : float, N s/m
        Dashpot coefficient (>= 0), law "dashpot".
    A : float, s
        Kuwabara-Kono dissipative time (>= 0), law "kuwabara-kono".
    alpha : float, s/m
        Hunt-Crossley coefficient (>= 0), law "hunt-crossley".
    gamma : float, N (s/m)^p
        Power-law coefficient (>= 0), law "power".
    p : float, dimensionless
        Power-law exponent of the rate (> 0), law "power".
    eps : float, dimensionless
        Unloading / loading force ratio, 0 < eps <= 1, law "hysteretic".
    drag_tau : float, s, optional
        On-site drag ``-m v / drag_tau`` on every bead, not the striker (> 0; ``inf`` is no drag); with any law.

    Attributes
    ----------
    parameters : dict
        Name -> value of the law's coefficients, plus ``drag_tau`` when set.
    lossless : bool
        True when nothing dissipates (all coefficients zero, ``eps = 1``, no drag).

    Raises
    ------
    ValueError
        An unknown law (the valid ones named), a coefficient the law does not take or a missing one (what the
        law needs named), a value out of range.

    Examples
    --------
    >>> import sim
    >>> d = sim.Dissipation("kuwabara-kono", A=1e-7, drag_tau=0.02)
    >>> d.parameters
    {'A': 1e-07, 'drag_tau': 0.02}
    >>> sim.Dissipation("hysteretic", eps=1.0).lossless
    True
    """

    law: str | None
    _: KW_ONLY
    c: float | None = None
    A: float | None = None
    alpha: float | None = None
    gamma: float | None = None
    p: float | None = None
    eps: float | None = None
    drag_tau: float | None = None

    def __post_init__(self):
        law = self.law
        if law is not None and law not in LAWS:
            raise ValueError(f"Unknown dissipation law: {law!r}; use one of {', '.join(map(repr, LAWS))} "
                             "or None (drag only)")
        need = [name for name, _unit in LAWS.get(law, ())]
        given = [name for name in _COEFFS if getattr(self, name) is not None]
        extra = [name for name in given if name not in need]
        missing = [name for name in need if name not in given]
        what = (f"law {law!r} takes " + ", ".join(f"{n} ({u})" for n, u in LAWS[law])) if law is not None \
            else "law None (drag only) takes no contact coefficient"
        if extra:
            raise ValueError(f"Dissipation: {', '.join(extra)} given, but {what}")
        if missing:
            raise ValueError(f"Dissipation: {', '.join(missing)} missing; {what}")
        units = dict(LAWS.get(law, ()))
        for name in given:
            val = _number(getattr(self, name), name, units[name])
            if not math.isfinite(val):
                raise ValueError(f"Dissipation {name}={val!r} {units[name]}; need a finite value")
            if name == "eps":
                if not 0.0 < val <= 1.0:
                    raise ValueError(f"Dissipation eps={val!r}; need 0 < eps <= 1 (unloading / loading force)")
            elif name == "p":
                if val <= 0.0:
                    raise ValueError(f"Dissipation p={val!r}; need p > 0 (exponent of the compression rate)")
            elif val < 0.0:
                raise ValueError(f"Dissipation {name}={val!r} {units[name]}; need >= 0 (a negative one feeds energy)")
            object.__setattr__(self, name, val)
        if self.drag_tau is not None:
            tau = _number(self.drag_tau, "drag_tau", "s")
            if not tau > 0.0:
                raise ValueError(f"Dissipation drag_tau={self.drag_tau!r} s; need > 0 (inf: no drag)")
            object.__setattr__(self, "drag_tau", tau)

    @property
    def parameters(self):
        """The law's coefficients by name (plus ``drag_tau`` when set), floats in the units of :data:`LAWS`."""
        out = {name: getattr(self, name) for name, _unit in LAWS.get(self.law, ())}
        if self.drag_tau is not None:
            out["drag_tau"] = self.drag_tau
        return out

    @property
    def units(self):
        """Unit of each entry of :attr:`parameters`."""
        out = dict(LAWS.get(self.law, ()))
        if self.drag_tau is not None:
            out["drag_tau"] = "s"
        return out

    @property
    def lossless(self):
        """True when nothing dissipates (all coefficients zero, ``eps = 1``, no drag or ``drag_tau = inf``)."""
        drag = self.drag_tau is not None and math.isfinite(self.drag_tau)
        if drag:
            return False
        if self.law == "hysteretic":
            return self.eps == 1.0
        if self.law == "power":
            return self.gamma == 0.0
        return all(v == 0.0 for k, v in self.parameters.items() if k != "drag_tau")

    @property
    def has_drag(self):
        """True with a finite ``drag_tau``."""
        return self.drag_tau is not None and math.isfinite(self.drag_tau)

    def describe(self):
        """One line for humans: ``"kuwabara-kono A=1.05e-07 s, drag_tau=0.02 s"``."""
        units = self.units
        body = ", ".join(f"{k}={v:.6g} {units[k]}".replace(" dimensionless", "") for k, v in self.parameters.items())
        return f"{self.law or 'drag'} {body}".strip()

    def __repr__(self):
        args = ", ".join([repr(self.law)] + [f"{k}={v!r}" for k, v in self.parameters.items()])
        return f"Dissipation({args})"

    @property
    def spec(self):
        """The text :meth:`parse` reads back: ``"kuwabara-kono:A=1.05e-07,drag_tau=0.02"`` (repr-exact values)."""
        return f"{self.law or 'none'}:" + ",".join(f"{k}={v!r}" for k, v in self.parameters.items())

    @classmethod
    def parse(cls, text, *, drag_tau=None):
        """Parse ``"LAW:NAME=VALUE[,NAME=VALUE...]"`` (e.g. ``"kuwabara-kono:A=1.05e-7"``, ``"power:gamma=5,p=1.75"``).

        ``"none"`` (or an empty string) is no contact law (give ``drag_tau``). ``drag_tau`` may be one of the
        NAME=VALUE pairs or the keyword (not both).

        Raises
        ------
        ValueError
            A malformed entry (the expected form named) or anything :class:`Dissipation` refuses.
        """
        text = str(text).strip()
        law, _sep, rest = text.partition(":")
        law = law.strip().lower()
        kw = {}
        for item in filter(None, (x.strip() for x in rest.split(","))):
            name, eq, val = item.partition("=")
            if not eq:
                raise ValueError(f"dissipation {text!r}: {item!r} is not NAME=VALUE; expected LAW:NAME=VALUE[,...] "
                                 "such as kuwabara-kono:A=1.05e-7")
            kw[name.strip()] = _number(val.strip(), name.strip(), "")
        unknown = [n for n in kw if n not in _COEFFS and n != "drag_tau"]
        if unknown:
            raise ValueError(f"dissipation {text!r}: unknown coefficient {', '.join(unknown)}; "
                             f"the laws take {', '.join(_COEFFS)} (and drag_tau)")
        if "drag_tau" in kw and drag_tau is not None:
            raise ValueError(f"dissipation {text!r}: drag_tau given twice (in the text and as a keyword)")
        if drag_tau is not None:
            kw["drag_tau"] = drag_tau
        return cls(None if law in ("", "none") else law, **kw)


def _number(x, name, unit):
    try:
        return float(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"Dissipation {name}={x!r} is not a number ({unit})".replace(" ()", "")) from e


def kernel_arguments(dissipation, beta, masses, has_striker):
    """``(law, (clin, kkk, khc, khy, pw, q4, g, gm))`` for the kernel :func:`sim._kernels.lossy_kernel` picks
    (private helper).

    ``beta`` (K+1,) padded contact coefficients (0 on a missing wall), ``masses`` (K,) of the bodies (the
    striker first when ``has_striker``: it gets no drag). ``g``, ``gm`` are None without drag (the kernel's
    drag-free specialisation); ``q4 = 4 p`` for a power law with a quarter exponent, else 0.
    """
    clin = np.zeros(beta.size)
    kkk = khc = khy = 0.0
    code, pw = _CODES[dissipation.law], 1.0
    exists = beta > 0
    law = dissipation.law
    if law == "dashpot":
        clin[exists] = dissipation.c
    elif law == "kuwabara-kono":
        kkk = 1.5 * dissipation.A
        clin = kkk * beta                       # the kernel's kkk * beta_j, made once (the same product)
    elif law == "hunt-crossley":
        khc = 1.5 * dissipation.alpha
    elif law == "power":
        clin[exists] = dissipation.gamma
        pw = dissipation.p
    elif law == "hysteretic":
        khy = 1.0 - dissipation.eps
    q4 = _quarter_exponent(pw) if law == "power" else 0
    g = gm = None
    if dissipation.has_drag:
        k = masses.size
        g = np.zeros(k + 2)
        gm = np.zeros(k + 2)
        first = 1 + int(has_striker)
        g[first:-1] = 1.0 / dissipation.drag_tau
        gm[first:-1] = masses[first - 1:] / dissipation.drag_tau
    return code, (clin, float(kkk), float(khc), float(khy), float(pw), q4, g, gm)


def _quarter_exponent(pw):
    """``4 p`` when ``p`` is a multiple of 1/4 in 1/4..4 (the kernels then take ``|d'|^p`` as products of powers
    and square roots instead of the vectorised exp/log form of any other p, about twice as fast), else 0."""
    q4 = int(round(4.0 * pw))
    if abs(4.0 * pw - q4) > 1e-12 or q4 < 1 or q4 > 16:
        return 0
    return q4


def restitution(dissipation, v, *, r1, r2=None, material="chrome_steel", dt=None):
    """Coefficient of restitution of a free binary collision under a contact law.

    Sphere 1 (radius ``r1``) hits sphere 2 (radius ``r2``, at rest) or, with ``r2=None``, a rigid flat wall of the
    same material, at speed ``v``; ``e`` = separation speed / approach speed once the contact has opened. The
    collision is simulated with :func:`sim.simulate` (RK4, the same kernel as the chains); drag is left out (it
    is not a contact law).

    Parameters
    ----------
    dissipation : Dissipation
    v : float or array_like, m/s
        Impact speed(s) (> 0).
    r1 : float, m
        Radius of the moving sphere.
    r2 : float, m, optional
        Radius of the sphere at rest; None: a wall.
    material : str or Material
        A name of :data:`sim.MATERIALS` or a Material (both bodies).
    dt : float, s, optional
        Time step; default 1/2000 of the elastic contact time at each speed (e converged to ~1e-6).

    Returns
    -------
    e : float or ndarray (the shape of ``v``), dimensionless

    Raises
    ------
    ValueError
        A bad ``dissipation``, ``material``, radius or speed.

    Examples
    --------
    Two 19.05 mm chrome-steel beads with a 6 N s/m dashpot at 0.94 m/s (docs/DESIGN.md, Dissipation):

    >>> import sim
    >>> round(float(sim.restitution(sim.Dissipation("dashpot", c=6.0), 0.94, r1=9.525e-3, r2=9.525e-3)), 4)
    0.9866
    """
    from .simulate import _HERTZ_TAU, simulate  # lazy: circular (sim.simulate imports this module)

    if not isinstance(dissipation, Dissipation):
        raise ValueError(f"dissipation must be a sim.Dissipation, got {type(dissipation).__name__}")
    if isinstance(material, str):
        if material not in MATERIALS:
            raise ValueError(f"Unknown material: {material!r}; use one of {', '.join(map(repr, MATERIALS))} "
                             "or a sim.Material")
        material = MATERIALS[material]
    elif not isinstance(material, Material):
        raise ValueError(f"material must be a name or a sim.Material, got {type(material).__name__}")
    radii = [r1] if r2 is None else [r1, r2]
    chain = Chain(radii, material, wall_left=False, wall_right=r2 is None)
    law = replace(dissipation, drag_tau=None)
    vs = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(vs)) or np.any(vs <= 0):
        raise ValueError(f"v={v!r} m/s; need finite impact speeds > 0")
    m = chain.masses
    mu = m[0] if r2 is None else m[0] * m[1] / (m[0] + m[1])
    beta = float(hertz_beta(material, r1, r2))
    out = np.empty(vs.shape)
    for idx, vi in np.ndenumerate(vs):
        tau = _HERTZ_TAU * (5.0 * mu * vi * vi / (4.0 * beta)) ** 0.4 / vi
        h = tau / 2000.0 if dt is None else float(dt)
        n_sub = 50
        fs = 1.0 / (n_sub * h)
        t_end = 1.5 * tau
        for _attempt in range(6):
            res = simulate(chain, t_end, None, initial_velocity=[vi] + [0.0] * (len(radii) - 1), dt=h,
                           sample_rate=fs, dissipation=law)
            if r2 is None:
                gap, rate, sep = res.u[0, -1], res.v[0, -1], -res.v[0, -1]
            else:
                gap, rate, sep = res.u[0, -1] - res.u[1, -1], res.v[0, -1] - res.v[1, -1], res.v[1, -1] - res.v[0, -1]
            if gap < 0.0 and rate <= 0.0:
                break
            t_end *= 2.0
        else:
            raise ValueError(f"the contact did not open within {t_end:.3g} s at v={vi!r} m/s (a sticking law?)")
        out[idx] = sep / vi
    return float(out) if out.ndim == 0 else out


def contact_forces(dissipation, d, dd, beta, damping=None):
    """Contact forces (N) under a law, from compressions and their rates (numpy, any matching shapes).

    ``d`` compression (m), ``dd`` its rate (m/s), ``beta`` Hertz coefficients (N/m^1.5, broadcast), ``damping``
    a per-contact dashpot array (broadcast) used when ``dissipation`` is None. The hysteretic law unloads where
    ``dd < 0`` (the kernel decides it at each step's start, so at the samples the two agree). Total clipped at
    zero; zero where ``d <= 0``.
    """
    dp = np.maximum(d, 0.0)
    s = np.sqrt(dp)
    fe = beta * dp * s
    law = None if dissipation is None else dissipation.law
    if dissipation is None and damping is not None:
        f = fe + damping * dd
    elif law == "dashpot":
        f = fe + dissipation.c * dd
    elif law == "kuwabara-kono":
        f = fe + 1.5 * beta * dissipation.A * s * dd
    elif law == "hunt-crossley":
        f = fe * (1.0 + 1.5 * dissipation.alpha * dd)
    elif law == "power":
        f = fe + dissipation.gamma * np.sign(dd) * np.abs(dd) ** dissipation.p
    elif law == "hysteretic":
        f = np.where(dd < 0, dissipation.eps * fe, fe)
    else:
        f = fe
    return np.where(d > 0, np.maximum(f, 0.0), 0.0)
