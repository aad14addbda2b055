"""Sweep grids: ``NAME=VALUES`` parsing, the product grid and the points it resolves to.

A grid is an ordered mapping ``name -> list of values`` over the sweep parameters
(:data:`PARAMETERS`); its points are the full product, the first name varying slowest. Every
check that can be made before a simulation runs is made here (:func:`resolve_points`), so a grid
that cannot be valid is refused with :class:`GridError` and nothing runs.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

import sim
from sim.chain import light_radius

from .. import defaults as _dflt

__all__ = ["PARAMETERS", "GridError", "parse_values", "parse_assignment", "parse_grid", "Point", "resolve_points",
           "product"]

#: Sweep parameters: name -> (unit, meaning).
PARAMETERS = {
    "mass_ratio": ("", "m/M, light over heavy bead mass; light diameter = heavy_d * mass_ratio**(1/3)"),
    "light_diameter_mm": ("mm", "light bead diameter"),
    "striker_mass_ratio": ("", "M0/M, striker over heavy bead mass; striker diameter = heavy_d * (M0/M)**(1/3)"),
    "v0": ("m/s", "impact velocity (served by the exact Hertz rescaling of one simulation)"),
    "n_beads": ("", "number of beads (alternating, heavy first, wall at the far end)"),
    "damping": ("N s/m", "dashpot per contact (0: off)"),
}

#: Half-width of the leading-pulse energy window: 7 particles centred on P.
ENERGY_HALF_WINDOW = 3


class GridError(ValueError):
    """A sweep grid or setting that cannot be valid (refused before anything runs)."""


class SweepWarning(UserWarning):
    """A sweep setting that runs but cannot give every requested metric (e.g. a record too short for it)."""


def _number(text, name):
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise GridError(f"{name}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise GridError(f"{name}: {text!r} is not a finite number")
    return x


def parse_values(text, name="values"):
    """Parse a VALUES string: ``a:b:n`` (n points from a to b, both included) or ``x,y,z``.

    Parameters
    ----------
    text : str
    name : str
        Parameter name, for the error message.

    Returns
    -------
    list of float

    Raises
    ------
    GridError
        Bad syntax, ``n`` not an integer >= 1, a value that is not a finite number, an empty list.

    Examples
    --------
    >>> parse_values("0.25:1:4")
    [0.25, 0.5, 0.75, 1.0]
    >>> parse_values("0.94, 1.5")
    [0.94, 1.5]
    """
    s = str(text).strip()
    if not s:
        raise GridError(f"{name}: no values (expected a:b:n or a comma list)")
    if ":" in s:
        parts = s.split(":")
        if len(parts) != 3:
            raise GridError(f"{name}: {s!r} is not a range; expected a:b:n (n points from a to b, both included)")
        a, b = _number(parts[0], name), _number(parts[1], name)
        try:
            n = int(parts[2])
        except ValueError:
            raise GridError(f"{name}: {s!r}: the point count {parts[2]!r} is not an integer") from None
        if n < 1:
            raise GridError(f"{name}: {s!r}: need at least 1 point, got n={n}")
        if n == 1 and a != b:
            raise GridError(f"{name}: {s!r}: one point cannot span {a:g} to {b:g}; use n >= 2 or a single value")
        return [float(x) for x in np.linspace(a, b, n)]
    items = [p.strip() for p in s.split(",")]
    if any(not p for p in items):
        raise GridError(f"{name}: {s!r} has an empty item in its comma list")
    return [_number(p, name) for p in items]


def parse_assignment(text):
    """Parse ``NAME=VALUES`` into ``(name, values)`` (name checked against :data:`PARAMETERS`)."""
    s = str(text)
    if "=" not in s:
        raise GridError(f"{s!r}: expected NAME=VALUES, e.g. mass_ratio=0.1:1:10; names: {', '.join(PARAMETERS)}")
    name, vals = s.split("=", 1)
    name = name.strip()
    if name not in PARAMETERS:
        raise GridError(f"unknown sweep parameter {name!r}; use one of {', '.join(PARAMETERS)}")
    return name, parse_values(vals, name)


def parse_grid(assignments):
    """Parse several ``NAME=VALUES`` strings into a grid ``{name: [values]}`` (order kept).

    Raises
    ------
    GridError
        A name given twice, or any error of :func:`parse_assignment`.
    """
    grid = {}
    for a in assignments:
        name, vals = parse_assignment(a)
        if name in grid:
            raise GridError(f"{name} is given twice; give each parameter once")
        grid[name] = vals
    return grid


def product(grid):
    """The full product of a grid: a list of ``{name: value}`` dicts, first name slowest."""
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


@dataclass(frozen=True)
class Point:
    """One point of a sweep: every parameter resolved (SI units unless the name says otherwise).

    Attributes
    ----------
    index : int
        Row of the point in the sweep (grid order).
    mass_ratio, light_diameter_mm, striker_mass_ratio, v0, n_beads, damping
        The parameters by their sweep names (``v0`` in m/s, ``damping`` in N s/m, 0 when off).
    case : str
        Paper chain that gave the defaults (heavy and light diameters).
    heavy_diameter_mm : float
    t_end : float, s
        Record length at this point's ``v0``.
    energy_at : tuple of int
        Particles P of the ``E_lead_p{P}`` metric.
    sample_rate : float, Hz
        Stored sample rate of the simulation at this point's ``v0``.
    dt : float, s
        Integration step at this point's ``v0``.
    method : str
        Integrator (``sim.simulate``'s ``method``).
    horizon : float or None, s
        The part of the record (``t <= horizon``, at this point's ``v0``) that every point of its ``v0`` axis
        covers: the metrics use only what the leading pulse did inside it, so the axis's points use the same
        beads (set by the runner; None: the whole record).
    """

    index: int
    mass_ratio: float
    light_diameter_mm: float
    striker_mass_ratio: float
    v0: float
    n_beads: int
    damping: float
    case: str
    heavy_diameter_mm: float
    t_end: float | None
    energy_at: tuple = ()
    sample_rate: float = _dflt.SWEEP_SAMPLE_RATE_HZ
    dt: float = _dflt.DT_S
    method: str = _dflt.METHOD
    horizon: float | None = None

    @property
    def params(self):
        """The six sweep parameters as a dict, in :data:`PARAMETERS` order."""
        return {n: getattr(self, n) for n in PARAMETERS}

    def chain(self):
        """The :class:`sim.Chain`: alternating heavy/light chrome steel, heavy first, wall at the far end."""
        chain = sim.diatomic_chain(int(self.n_beads), 0.5e-3 * self.heavy_diameter_mm,
                                   light_radius=0.5e-3 * self.light_diameter_mm, material=sim.CHROME_STEEL, wall=True)
        chain.name = self.case
        return chain

    def striker(self, v0=None):
        """The :class:`sim.Striker` (a chrome-steel sphere of mass ``striker_mass_ratio * M``)."""
        r = light_radius(0.5e-3 * self.heavy_diameter_mm, self.striker_mass_ratio)
        return sim.Striker(velocity=self.v0 if v0 is None else v0, radius=r, material=sim.CHROME_STEEL)

    def group_key(self):
        """Points with equal keys differ only in ``v0`` and share one simulation (undamped)."""
        return (self.mass_ratio, self.light_diameter_mm, self.striker_mass_ratio, self.n_beads, self.damping)


def _positive(name, vals, *, allow_zero=False):
    for x in vals:
        if not (x > 0 or (allow_zero and x == 0)):
            need = ">= 0" if allow_zero else "> 0"
            raise GridError(f"{name}={x:g} cannot be valid; need {name} {need}")


def resolve_points(grid, *, case="R1", n_beads=_dflt.N_BEADS, v0=_dflt.V0_M_S, damping=0.0, t_end=None,
                   energy_at=_dflt.SWEEP_ENERGY_AT, sample_rate=_dflt.SWEEP_SAMPLE_RATE_HZ, dt=_dflt.DT_S,
                   method=_dflt.METHOD):
    """Check a grid against the settings and resolve every point (nothing is simulated).

    Parameters
    ----------
    grid : dict of {str: sequence of float}
        ``{name: values}``, names from :data:`PARAMETERS`; or a list of ``NAME=VALUES`` strings.
    case : {"AR1", "R1", "AR2", "R2"}
        Paper chain giving the heavy and light diameters where the grid does not.
    n_beads, v0, damping : int, float (m/s), float (N s/m)
        Values of the parameters the grid does not sweep.
    t_end : float or None, s
        Record length; None: estimated per point (:func:`ldvkit.sweep.metrics.default_t_end`).
    energy_at : sequence of int
        Particles P of ``E_lead_p{P}``; each needs ``4 <= P <= n_beads - 3``.
    sample_rate, dt : float, Hz and s
        Stored sample rate and integration step (at the point's ``v0``; ``dt`` is lowered where a light
        bead's contact time needs it).
    method : str
        ``sim.simulate`` method.

    Returns
    -------
    list of Point
        In grid order (product of the grid, first name slowest).

    Raises
    ------
    GridError
        Unknown names, both ``mass_ratio`` and ``light_diameter_mm``, a ratio, diameter, velocity or bead
        count that cannot be valid, ``damping`` with ``v0`` (the Hertz rescaling needs an undamped chain),
        an ``energy_at`` particle outside its chain, an unknown case or method.
    """
    if not isinstance(grid, dict):
        grid = parse_grid(grid)
    for name in grid:
        if name not in PARAMETERS:
            raise GridError(f"unknown sweep parameter {name!r}; use one of {', '.join(PARAMETERS)}")
        if len(grid[name]) == 0:
            raise GridError(f"{name}: no values")
    key = str(case).upper()
    if key not in sim.PAPER_CASES:
        raise GridError(f"Unknown case: {case!r}; use one of {', '.join(sim.PAPER_CASES)}")
    if method not in sim.METHODS:
        raise GridError(f"Unknown method: {method!r}; use one of {', '.join(sim.METHODS)}")
    if "mass_ratio" in grid and "light_diameter_mm" in grid:
        raise GridError("mass_ratio and light_diameter_mm both set the light bead; sweep one of them")
    vals = {n: [float(x) for x in grid[n]] for n in grid}
    for n, v in vals.items():
        if len(set(v)) != len(v):
            dup = next(x for x in v if v.count(x) > 1)
            raise GridError(f"{n}={dup:g} is given twice; every point of a sweep must be distinct")
    _positive("mass_ratio", vals.get("mass_ratio", []))
    _positive("light_diameter_mm", vals.get("light_diameter_mm", []))
    _positive("striker_mass_ratio", vals.get("striker_mass_ratio", []))
    _positive("v0", vals.get("v0", []) + [float(v0)])
    _positive("damping", vals.get("damping", []) + [float(damping)], allow_zero=True)
    for x in vals.get("mass_ratio", []):
        if x > 1:
            raise GridError(f"mass_ratio={x:g} cannot be valid: m/M is light over heavy, need 0 < mass_ratio <= 1")
    dh, dl_case, _, _ = sim.PAPER_CASES[key]
    for x in vals.get("light_diameter_mm", []):
        if x > dh:
            raise GridError(f"light_diameter_mm={x:g} is larger than the heavy bead ({dh:g} mm); "
                            "need 0 < light_diameter_mm <= heavy diameter")
    nb = vals.get("n_beads", [n_beads])
    for x in nb:
        if float(x) != int(x) or int(x) < 1:
            raise GridError(f"n_beads={x:g} cannot be valid; need an integer >= 1")
    damped = any(x > 0 for x in vals.get("damping", [float(damping)]))
    if damped and "v0" in grid and len(set(vals["v0"])) > 1:
        raise GridError("v0 is served by the Hertz rescaling of one simulation, which a damped chain breaks "
                        "(a dashpot scales like v0, not v0^(6/5)); sweep v0 with damping=0, or run one sweep "
                        "per impact velocity")
    if damped and method != "rk4":
        raise GridError(f"damping is only implemented for method='rk4' (sim.simulate), not {method!r}")
    if t_end is not None and not (float(t_end) > 0 and math.isfinite(float(t_end))):
        raise GridError(f"t_end={t_end!r} s; need a finite value > 0")
    if not (float(sample_rate) > 0 and math.isfinite(float(sample_rate))):
        raise GridError(f"sample_rate={sample_rate!r} Hz; need a finite value > 0")
    if not (float(dt) > 0 and float(dt) <= 1.0 / float(sample_rate)):
        raise GridError(f"dt={dt!r} s; need 0 < dt <= 1/sample_rate")
    e_at = tuple(int(p) for p in energy_at)
    for p in energy_at:
        if float(p) != int(p):
            raise GridError(f"energy_at particle {p!r} is not an integer")
    h = ENERGY_HALF_WINDOW
    for n in nb:
        for p in e_at:
            if not (h + 1 <= p <= int(n) - h):
                raise GridError(f"E_lead_p{p}: the 7-particle window around particle {p} does not fit a chain of "
                                f"{int(n)} beads; need {h + 1} <= P <= n_beads - {h}")
    points = []
    for i, combo in enumerate(product({n: vals[n] for n in grid}) if grid else [{}]):
        mr = combo.get("mass_ratio")
        dl = combo.get("light_diameter_mm")
        if mr is None:
            dl = dl_case if dl is None else dl
            mr = (dl / dh) ** 3
        else:
            dl = light_radius(dh, mr)                 # (a diameter: the same scaling)
        points.append(Point(index=i, mass_ratio=float(mr), light_diameter_mm=float(dl),
                            striker_mass_ratio=float(combo.get("striker_mass_ratio", 1.0)),
                            v0=float(combo.get("v0", v0)), n_beads=int(combo.get("n_beads", n_beads)),
                            damping=float(combo.get("damping", damping)), case=key, heavy_diameter_mm=float(dh),
                            t_end=None if t_end is None else float(t_end), energy_at=e_at,
                            sample_rate=float(sample_rate), dt=float(dt), method=str(method)))
    return points
