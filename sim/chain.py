"""Materials and bead chains: radii, masses and Hertz contact coefficients (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Material",
    "CHROME_STEEL",
    "MATERIALS",
    "Chain",
    "PAPER_CASES",
    "paper_chain",
    "diatomic_chain",
    "hertz_beta",
    "light_radius",
]


@dataclass(frozen=True)
class Material:
    """Isotropic elastic material.

    Parameters
    ----------
    E : float
        Young's modulus, Pa (> 0).
    nu : float
        Poisson's ratio, dimensionless, in (-1, 0.5).
    rho : float
        Density, kg/m^3 (> 0).
    """

    E: float
    nu: float
    rho: float

    def __post_init__(self):
        for name, lo, hi in (("E", 0.0, math.inf), ("rho", 0.0, math.inf), ("nu", -1.0, 0.5)):
            val = getattr(self, name)
            try:
                val = float(val)
            except (TypeError, ValueError) as e:
                raise ValueError(f"Material {name}={val!r} is not a number") from e
            if not (lo < val < hi) or not math.isfinite(val):
                raise ValueError(f"Material {name}={val!r} out of range; need {lo} < {name} < {hi}")
            object.__setattr__(self, name, val)

    @property
    def stiffness(self):
        """Hertz prefactor 2E / (3 (1 - nu^2)), Pa."""
        return 2.0 * self.E / (3.0 * (1.0 - self.nu**2))

    def sphere_mass(self, radius):
        """Mass (kg) of a sphere of ``radius`` (m): 4/3 pi R^3 rho."""
        return 4.0 / 3.0 * math.pi * np.asarray(radius, dtype=float) ** 3 * self.rho


#: Chrome steel (paper, DESIGN.md): E = 210 GPa, nu = 0.29, rho = 7810 kg/m^3.
CHROME_STEEL = Material(E=210e9, nu=0.29, rho=7810.0)
#: Named materials (the one table: ldvkit's experiment.toml ``material = "..."`` reads it).
MATERIALS = {"chrome_steel": CHROME_STEEL}


def hertz_beta(material, r1, r2=None):
    """Hertz coefficient beta (N/m^1.5) of a sphere-sphere or sphere-wall contact.

    Parameters
    ----------
    material : Material
        Common material of both bodies.
    r1, r2 : float or ndarray, m
        Radii; ``r2=None`` (or ``inf``) is a flat wall.

    Returns
    -------
    beta : float or ndarray, N/m^1.5
        ``2E/(3(1-nu^2)) sqrt(R1 R2/(R1+R2))`` for two spheres, ``2E sqrt(R)/(3(1-nu^2))``
        for a sphere on a wall (paper, supplement eqs. S2-S3).
    """
    r1 = np.asarray(r1, dtype=float)
    if r2 is None:
        reff = r1
    else:
        r2 = np.asarray(r2, dtype=float)
        reff = np.where(np.isinf(r2), r1, r1 * r2 / (r1 + r2))
    out = material.stiffness * np.sqrt(reff)
    return float(out) if out.ndim == 0 else out


class Chain:
    """A straight chain of spheres of one material, optionally between rigid walls.

    Parameters
    ----------
    radii : array_like, shape (n_beads,), m
        Bead radii, bead 1 (the one the striker hits) first. All > 0.
    material : Material, optional
        Common material (default :data:`CHROME_STEEL`).
    wall_left, wall_right : bool
        Rigid flat wall of the same material before bead 1 / after the last bead.
    masses : array_like, shape (n_beads,), kg, optional
        Override of the sphere masses (e.g. a sensor bead with an embedded piezo); contact
        coefficients still follow the radii.
    name : str, optional
        Label ("R1" for the paper chains).

    Attributes
    ----------
    n_beads : int
    radii : ndarray, m
    masses : ndarray, kg
    heavy : ndarray of bool
        True where ``mass >= (min + max) / 2``; all True for a homogeneous chain.
    positions : ndarray, m
        Equilibrium centre of each bead from the left surface of bead 1 (touching beads).
    bead_beta : ndarray, shape (n_beads - 1,), N/m^1.5
        Hertz coefficients between consecutive beads.
    wall_left_beta, wall_right_beta : float or None
        Wall contact coefficients (None without that wall).
    """

    def __init__(self, radii, material=CHROME_STEEL, wall_left=False, wall_right=True, masses=None,
                 name=None):
        try:
            r = np.array(radii, dtype=float).ravel()
        except (TypeError, ValueError) as e:
            raise ValueError(f"radii must be numbers (m), got {radii!r}") from e
        if r.size < 1:
            raise ValueError("Chain needs at least one bead; got radii of length 0")
        bad = ~np.isfinite(r) | (r <= 0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"radius of bead {i + 1} is {float(r[i])!r} m; radii must be finite and > 0")
        if not isinstance(material, Material):
            raise ValueError(f"material must be a sim.Material, got {material!r}")
        self._radii = r
        self._radii.setflags(write=False)
        self.material = material
        self.wall_left = bool(wall_left)
        self.wall_right = bool(wall_right)
        self.name = name
        if masses is None:
            m = material.sphere_mass(r)
        else:
            try:
                m = np.array(masses, dtype=float).ravel()
            except (TypeError, ValueError) as e:
                raise ValueError(f"masses must be numbers (kg), got {masses!r}") from e
            if m.shape != r.shape:
                raise ValueError(f"masses has {m.size} values; need one per bead ({r.size})")
            bad = ~np.isfinite(m) | (m <= 0)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(f"mass of bead {i + 1} is {float(m[i])!r} kg; masses must be finite and > 0")
        self._masses = m
        self._masses.setflags(write=False)

    # --- derived, never stored twice ---
    @property
    def radii(self):
        """Bead radii, m (read-only view)."""
        return self._radii

    @property
    def masses(self):
        """Bead masses, kg (read-only view)."""
        return self._masses

    @property
    def n_beads(self):
        """Number of beads."""
        return self._radii.size

    @property
    def heavy(self):
        """Bool per bead: mass >= midpoint of min and max mass (all True when homogeneous)."""
        m = self._masses
        return m >= 0.5 * (m.min() + m.max())

    @property
    def positions(self):
        """Equilibrium bead centres, m, from the left surface of bead 1 (touching beads)."""
        r = self._radii
        return np.cumsum(2.0 * r) - r

    @property
    def bead_beta(self):
        """Hertz coefficients (N/m^1.5) between bead n and n+1, shape (n_beads - 1,)."""
        r = self._radii
        return np.atleast_1d(hertz_beta(self.material, r[:-1], r[1:])) if r.size > 1 else np.zeros(0)

    @property
    def wall_left_beta(self):
        return hertz_beta(self.material, self._radii[0]) if self.wall_left else None

    @property
    def wall_right_beta(self):
        return hertz_beta(self.material, self._radii[-1]) if self.wall_right else None

    def contact_beta(self, striker=None):
        """Hertz coefficients (N/m^1.5) of every contact in DESIGN order.

        Order: left wall (if any), striker-bead 1 (if ``striker``), bead 1-2, ..., bead N-right
        wall (if any).

        Parameters
        ----------
        striker : Striker, optional
            With ``striker.radius`` None the striker has bead 1's radius.
        """
        out = []
        if self.wall_left:
            out.append(self.wall_left_beta)
        if striker is not None:
            rs = striker.radius if striker.radius is not None else self._radii[0]
            out.append(hertz_beta(self.material, rs, self._radii[0]))
        out.extend(self.bead_beta.tolist())
        if self.wall_right:
            out.append(self.wall_right_beta)
        return np.array(out, dtype=float)

    def n_contacts(self, striker=None):
        """Number of contacts (DESIGN order) with or without a striker."""
        return self.n_beads - 1 + int(self.wall_left) + int(self.wall_right) + int(striker is not None)

    def __repr__(self):
        return (f"Chain(name={self.name!r}, n_beads={self.n_beads}, wall_left={self.wall_left}, "
                f"wall_right={self.wall_right})")

    def __eq__(self, other):
        if not isinstance(other, Chain):
            return NotImplemented
        return (np.array_equal(self._radii, other._radii) and np.array_equal(self._masses, other._masses)
                and self.material == other.material and self.wall_left == other.wall_left
                and self.wall_right == other.wall_right)

    __hash__ = None


#: Paper table (supplement II): heavy diameter, light diameter (mm), nominal mass ratio, beads.
PAPER_CASES = {
    "AR1": (19.050, 19.050, 1.0, 32),
    "R1": (19.050, 15.978, 0.59, 34),
    "AR2": (19.050, 13.333, 0.34, 38),
    "R2": (19.050, 11.839, 0.24, 39),
}


def _alternating(n_beads, r_heavy, r_light):
    r = np.full(int(n_beads), float(r_heavy))
    r[1::2] = r_light
    return r


def _check_n_beads(n_beads):
    if isinstance(n_beads, bool) or not isinstance(n_beads, (int, np.integer)) or n_beads < 1:
        raise ValueError(f"n_beads={n_beads!r}; need an integer >= 1")
    return int(n_beads)


def paper_chain(case, n_beads=None):
    """One of the paper's four chains: alternating heavy/light chrome steel, heavy first, wall at the end.

    Parameters
    ----------
    case : {"AR1", "R1", "AR2", "R2"}
        Model ID of the paper's table (supplement II); case-insensitive.
    n_beads : int, optional
        Number of beads; default the table's (32, 34, 38, 39). The numerical studies use 300.

    Returns
    -------
    Chain
        With ``name == case``, ``wall_right=True``, ``wall_left=False``.

    Examples
    --------
    >>> import sim
    >>> c = sim.paper_chain("R1", n_beads=300)
    >>> round(float(c.masses[1] / c.masses[0]), 2)
    0.59
    """
    key = str(case).upper()
    if key not in PAPER_CASES:
        raise ValueError(f"Unknown case: {case!r}; use one of {', '.join(PAPER_CASES)}")
    dh, dl, _, n_default = PAPER_CASES[key]
    n = n_default if n_beads is None else _check_n_beads(n_beads)
    return Chain(_alternating(n, dh * 0.5e-3, dl * 0.5e-3), CHROME_STEEL, wall_left=False,
                 wall_right=True, name=key)


def light_radius(heavy_radius, mass_ratio):
    """Radius of a sphere of the same material as one of `heavy_radius` with `mass_ratio` times its mass.

    ``heavy_radius * mass_ratio**(1/3)`` (mass goes as the radius cubed): a chain's light bead (mass ratio
    m/M <= 1) or a striker (M0/M, any positive value).

    Parameters
    ----------
    heavy_radius : float, m
    mass_ratio : float
        Mass over the heavy sphere's mass, > 0.

    Returns
    -------
    float, m

    Examples
    --------
    >>> round(light_radius(9.525e-3, 0.59) * 1e3, 3)      # R1's light bead, mm
    7.989
    """
    mr = float(mass_ratio)
    if not (mr > 0 and math.isfinite(mr)):
        raise ValueError(f"mass_ratio={mass_ratio!r}; need a finite value > 0")
    return float(heavy_radius) * mr ** (1.0 / 3.0)


_light_radius = light_radius          # diatomic_chain's parameter `light_radius` shadows the function


def diatomic_chain(n_beads, heavy_radius, light_radius=None, mass_ratio=None, material=CHROME_STEEL,
                   wall=True):
    """An alternating heavy/light chain, heavy first.

    Parameters
    ----------
    n_beads : int
    heavy_radius : float, m
    light_radius : float, m, optional
        Give this or ``mass_ratio`` (not both); neither gives a homogeneous chain.
    mass_ratio : float, optional
        m_light / m_heavy in (0, 1]; the light radius is ``heavy_radius * mass_ratio**(1/3)``.
    material : Material
    wall : bool
        Rigid wall after the last bead.

    Returns
    -------
    Chain
    """
    n = _check_n_beads(n_beads)
    rh = float(heavy_radius)
    if not (rh > 0 and math.isfinite(rh)):
        raise ValueError(f"heavy_radius={heavy_radius!r} m; need a finite value > 0")
    if light_radius is not None and mass_ratio is not None:
        raise ValueError("give light_radius or mass_ratio, not both")
    if mass_ratio is not None:
        mr = float(mass_ratio)
        if not (0 < mr <= 1):
            raise ValueError(f"mass_ratio={mass_ratio!r}; need 0 < mass_ratio <= 1")
        rl = _light_radius(rh, mr)
    elif light_radius is not None:
        rl = float(light_radius)
        if not (rl > 0 and math.isfinite(rl)):
            raise ValueError(f"light_radius={light_radius!r} m; need a finite value > 0")
    else:
        rl = rh
    return Chain(_alternating(n, rh, rl), material, wall_left=False, wall_right=bool(wall))
