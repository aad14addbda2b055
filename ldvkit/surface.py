"""SurfaceMap: a particle-by-time velocity field, stitched from shots or taken from a simulation.

Arrays follow DESIGN.md: time is the last axis; ``v`` is (n_rep, n_p, n_t) in m/s with t = 0
at the impact, NaN where no good shot contributed.
"""
from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._deprecation import deprecated_attribute
from ._html import table
from ._stats import grid_step, nan_stats


def sphere_striker_beta(chain, striker_mass_kg) -> float | None:
    """Hertz coefficient (N/m^1.5) of a striker-bead 1 contact when only the striker's mass is known.

    The striker is taken as a sphere of the chain's material (radius from its mass and density), as
    :func:`sim.simulate` and ``experiment.toml`` describe it; the default of :attr:`SurfaceMap.striker_beta`
    for a map whose source did not give the contact.

    Parameters
    ----------
    chain : sim.Chain or None
    striker_mass_kg : float or None, kg

    Returns
    -------
    float or None
        None when the chain (with its material) or the striker mass is unknown.
    """
    if chain is None or striker_mass_kg is None or not hasattr(chain, "material"):
        return None
    import sim      # lazy: a map with a sim.Chain exists only once sim is loaded; import ldvkit must not load numba
    mat = chain.material
    r_s = (3.0 * float(striker_mass_kg) / (4.0 * math.pi * mat.rho)) ** (1.0 / 3.0)
    return float(sim.hertz_beta(mat, r_s, float(chain.radii[0])))


def _int_range(a) -> str:
    x = np.asarray(a).ravel()
    if x.size == 0:
        return "none"
    return f"{int(x.min())}" if x.min() == x.max() else f"{int(x.min())}..{int(x.max())}"

__all__ = ["SurfaceMap", "sphere_striker_beta"]


@dataclass
class SurfaceMap:
    """Velocity field over repetitions, particles and time.

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
        Common time grid, t = 0 at the impact (uniform).
    particles : ndarray of int, shape (n_p,)
        Particle numbers, 1-based.
    v : ndarray, shape (n_rep, n_p, n_t), m/s
        Particle velocity (after decoder scale and cosine correction); NaN where missing.
    positions_m : ndarray, shape (n_p,), m
        Equilibrium centre of each particle from the left surface of bead 1.
    masses_kg : ndarray, shape (n_p,), kg
    heavy : ndarray of bool, shape (n_p,)
    striker_velocity_m_s : ndarray, shape (n_rep, n_p), m/s
        Impact velocity of the shot behind each trace (NaN where missing or unknown).
    v0_nominal : float, m/s
        Nominal striker velocity (the one maps are rescaled to).
    striker_mass_kg : float or None, kg
        Striker mass M0 (for E0 = 1/2 M0 v0^2).
    bead_beta : ndarray, shape (n_p - 1,) or None, N/m^1.5
        Hertz coefficient between each listed particle and the next (only meaningful where
        particles are consecutive; NaN otherwise).
    stitching : str
        ``"rescaled"``, ``"rescaled (estimated v0)"``, ``"raw"`` or ``"simulation"``.
    repetitions : ndarray of int, shape (n_rep,)
    chain : sim.Chain or None
        The full chain when known (walls, all beads).
    provenance : dict
        Free-form provenance (source folder, versions, options); stored as HDF5 attributes.
    striker_beta : float or None, N/m^1.5
        Hertz coefficient of the striker-bead 1 contact, from the map's source: the simulation's own
        contact (:meth:`from_result`) or the experiment's striker (:func:`ldvkit.stitch.stitch`,
        :attr:`ldvkit.experiment.Experiment.striker_beta`). Left None on a map built with a ``chain``
        and a ``striker_mass_kg`` (by hand, or read from ``stitched.h5``, which stores the striker's mass
        only), it is that of a sphere of the chain's material and the striker's mass
        (:func:`sphere_striker_beta`); None when neither is known.
    """

    t: np.ndarray
    particles: np.ndarray
    v: np.ndarray
    positions_m: np.ndarray
    masses_kg: np.ndarray
    heavy: np.ndarray
    striker_velocity_m_s: np.ndarray
    v0_nominal: float
    striker_mass_kg: float | None = None
    bead_beta: np.ndarray | None = None
    stitching: str = "rescaled"
    repetitions: np.ndarray | None = None
    chain: object = None
    provenance: dict = field(default_factory=dict)
    striker_beta: float | None = None

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.particles = np.asarray(self.particles, dtype=int)
        self.v = np.asarray(self.v)
        if self.v.ndim == 2:
            self.v = self.v[None]
        n_rep, n_p, n_t = self.v.shape
        if self.t.shape != (n_t,):
            raise ValueError(f"t has shape {self.t.shape}, expected ({n_t},) to match v {self.v.shape}")
        if self.particles.shape != (n_p,):
            raise ValueError(f"particles has shape {self.particles.shape}, expected ({n_p},)")
        self.positions_m = np.asarray(self.positions_m, dtype=float)
        self.masses_kg = np.asarray(self.masses_kg, dtype=float)
        self.heavy = np.asarray(self.heavy, dtype=bool)
        for name in ("positions_m", "masses_kg", "heavy"):
            if getattr(self, name).shape != (n_p,):
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected ({n_p},)")
        self.striker_velocity_m_s = np.asarray(self.striker_velocity_m_s, dtype=float)
        if self.striker_velocity_m_s.ndim == 0:
            self.striker_velocity_m_s = np.full((n_rep, n_p), float(self.striker_velocity_m_s))
        if self.striker_velocity_m_s.shape != (n_rep, n_p):
            raise ValueError(f"striker_velocity_m_s has shape {self.striker_velocity_m_s.shape}, "
                             f"expected ({n_rep}, {n_p})")
        if self.repetitions is None:
            self.repetitions = np.arange(1, n_rep + 1)
        self.repetitions = np.asarray(self.repetitions, dtype=int)
        if self.bead_beta is not None:
            self.bead_beta = np.asarray(self.bead_beta, dtype=float)
        if self.striker_beta is None:
            self.striker_beta = sphere_striker_beta(self.chain, self.striker_mass_kg)
        elif not (float(self.striker_beta) > 0):
            raise ValueError(f"striker_beta = {self.striker_beta!r} N/m^1.5; need a value > 0 (or None: unknown)")
        else:
            self.striker_beta = float(self.striker_beta)

    # ---- shape --------------------------------------------------------------------------------
    @property
    def n_rep(self) -> int:
        return self.v.shape[0]

    @property
    def n_p(self) -> int:
        return self.v.shape[1]

    @property
    def n_t(self) -> int:
        return self.v.shape[2]

    @property
    def dt(self) -> float:
        """Time step of the grid, s."""
        return grid_step(self.t)

    @property
    def sample_rate(self) -> float:
        """Sample rate of the grid, Hz."""
        return 1.0 / self.dt

    fs = deprecated_attribute("fs", "sample_rate")

    @property
    def missing(self) -> np.ndarray:
        """(n_rep, n_p) bool: True where no good shot contributed a trace."""
        return np.all(np.isnan(self.v), axis=-1)

    @property
    def E0_J(self) -> float:
        """Nominal impact energy 1/2 M0 v0^2, J (NaN when the striker mass is unknown)."""
        if self.striker_mass_kg is None:
            return float("nan")
        return 0.5 * self.striker_mass_kg * self.v0_nominal ** 2

    # ---- statistics over repetitions ------------------------------------------------------------
    def mean(self) -> np.ndarray:
        """(n_p, n_t) mean over repetitions, ignoring missing traces (NaN where none)."""
        return nan_stats(self.v, axis=0)[0]

    def std(self, ddof: int = 1) -> np.ndarray:
        """(n_p, n_t) standard deviation over repetitions (ddof=1), NaN where fewer than ddof+1 traces."""
        return nan_stats(self.v, axis=0, ddof=ddof)[1]

    def count(self) -> np.ndarray:
        """(n_p,) number of repetitions with a trace, per particle."""
        return np.sum(~self.missing, axis=0)

    # ---- slicing ---------------------------------------------------------------------------------
    def select(self, particles=None, t_window=None, repetitions=None) -> "SurfaceMap":
        """A new map restricted to particle numbers in ``particles`` ((first, last) inclusive range or a
        list), times in ``t_window`` = (t_min, t_max) s inclusive, and/or the given repetitions."""
        pi = np.arange(self.n_p)
        if particles is not None:
            if isinstance(particles, tuple) and len(particles) == 2:
                pi = pi[(self.particles >= particles[0]) & (self.particles <= particles[1])]
            else:
                want = set(int(p) for p in particles)
                pi = pi[np.isin(self.particles, list(want))]
        ti = np.arange(self.n_t)
        if t_window is not None:
            ti = ti[(self.t >= t_window[0]) & (self.t <= t_window[1])]
        ri = np.arange(self.n_rep)
        if repetitions is not None:
            ri = ri[np.isin(self.repetitions, list(repetitions))]
        if pi.size == 0 or ti.size == 0 or ri.size == 0:
            raise ValueError(f"selection is empty (particles={particles}, t_window={t_window}, "
                             f"repetitions={repetitions}); map has particles {self.particles[0]}..{self.particles[-1]}, "
                             f"t {self.t[0]:.3g}..{self.t[-1]:.3g} s")
        bb = None
        if self.bead_beta is not None and self.bead_beta.size == self.n_p - 1:
            full = np.append(self.bead_beta, np.nan)
            sel = full[pi]
            # the contact after the last selected particle is not in the map
            bb = sel[:-1].copy()
            consecutive = np.diff(self.particles[pi]) == 1
            bb[~consecutive] = np.nan
        return SurfaceMap(self.t[ti], self.particles[pi], self.v[np.ix_(ri, pi, ti)], self.positions_m[pi],
                          self.masses_kg[pi], self.heavy[pi], self.striker_velocity_m_s[np.ix_(ri, pi)],
                          self.v0_nominal, self.striker_mass_kg, bb, self.stitching, self.repetitions[ri],
                          self.chain, dict(self.provenance), self.striker_beta)

    # ---- in a notebook ------------------------------------------------------------------------------
    def _peak(self):
        """Largest |v| over the map, m/s (NaN when nothing is finite); two reductions, no copy of ``v``."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if self.v.size == 0:
                return float("nan")
            return float(max(np.nanmax(self.v), -np.nanmin(self.v)))

    def _summary(self):
        n_miss = int(self.missing.sum())
        rate = f"{self.sample_rate / 1e6:.4g} MHz" if self.n_t > 1 else "one sample"
        v0 = f"{self.v0_nominal:.4g} m/s" if np.isfinite(self.v0_nominal) else "unknown"
        return {
            "shape": f"{self.n_rep} repetitions x {self.n_p} particles x {self.n_t} samples",
            "particles": f"{_int_range(self.particles)} ({int(self.heavy.sum())} heavy, "
                         f"{int((~self.heavy).sum())} light)",
            "repetitions": _int_range(self.repetitions),
            "time": f"{self.t[0] * 1e3:.4g}..{self.t[-1] * 1e3:.4g} ms at {rate}" if self.n_t else "none",
            "stitching": self.stitching,
            "v0 (nominal)": v0,
            "peak |v|": f"{self._peak():.4g} m/s",
            "missing traces": f"{n_miss} of {self.n_rep * self.n_p}",
        }

    def __repr__(self) -> str:
        d = self._summary()
        return (f"SurfaceMap({self.n_rep} rep x {self.n_p} particles {_int_range(self.particles)} x {self.n_t} "
                f"samples, t {d['time']}, {self.stitching}, v0 {d['v0 (nominal)']}, peak |v| {d['peak |v|']}, "
                f"{d['missing traces'].split()[0]} missing traces)")

    def _repr_html_(self) -> str:
        rows = list(self._summary().items())
        if self.striker_mass_kg is not None:
            rows.append(("E0 = 1/2 M0 v0^2", f"{self.E0_J * 1e3:.4g} mJ"))
        src = (self.provenance or {}).get("source") or (self.provenance or {}).get("loaded_from")
        if src:
            rows.append(("source", src))
        return table("SurfaceMap", rows)

    def plot(self, ax=None, **kw):
        """Particle-versus-time map of the velocity (:func:`ldvkit.plot.surface_map`); returns the Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`), shown inline in Jupyter.
        **kw
            Passed to :func:`ldvkit.plot.surface_map` (``statistic``, ``t_max``, ``vmin``, ``vmax``,
            ``cmap``, ``title``, ...).
        """
        from . import plot     # lazy: matplotlib loads only when a figure is asked for
        return plot.surface_map(self, ax=plot.notebook_axes(ax), **kw)

    def to_xarray(self):
        """The map as an :class:`xarray.Dataset` (needs the ``ldvkit[xarray]`` extra).

        Returns
        -------
        xarray.Dataset
            ``v`` (m/s) on dims ``(repetition, particle, time)`` (no copy of the map's array);
            ``striker_velocity_m_s`` (m/s) on ``(repetition, particle)``; ``bead_beta`` (N/m^1.5) on
            ``contact`` (the first particle of each contact) when known.  Coordinates ``repetition``,
            ``particle``, ``time`` (s), and per particle ``positions_m`` (m), ``masses_kg`` (kg),
            ``heavy``; every ``units`` in the variable's attrs.  Dataset attrs: ``v0_nominal`` (m/s),
            ``striker_mass_kg`` (kg, absent when unknown), ``stitching``, ``provenance`` (JSON text)
            and ``provenance.<key>`` for its simple entries, as in ``stitched.h5``.

        Notes
        -----
        ``xarray.open_dataset("stitched.h5", engine="h5netcdf", group="map")`` opens the file written by
        :meth:`save` with the same dims, coordinates and attrs (the file also holds ``t``,
        ``particles``, ``repetitions`` under their own names).  :meth:`from_xarray` reads either back.
        """
        try:
            import xarray as xr     # lazy: an optional extra (ldvkit[xarray])
        except ImportError as e:
            raise ImportError("SurfaceMap.to_xarray needs xarray: pip install 'ldvkit[xarray]'") from e
        from ._h5map import _json   # lazy: _h5map imports this module
        dims = ("repetition", "particle", "time")
        coords = {
            "repetition": ("repetition", self.repetitions, {"long_name": "repetition number"}),
            "particle": ("particle", self.particles, {"long_name": "particle number, 1-based from the struck end"}),
            "time": ("time", self.t, {"units": "s", "long_name": "time after the impact"}),
            "positions_m": ("particle", self.positions_m, {"units": "m"}),
            "masses_kg": ("particle", self.masses_kg, {"units": "kg"}),
            "heavy": ("particle", self.heavy),
        }
        data = {"v": (dims, self.v, {"units": "m/s", "long_name": "particle velocity"}),
                "striker_velocity_m_s": (dims[:2], self.striker_velocity_m_s, {"units": "m/s"})}
        if self.bead_beta is not None:
            coords["contact"] = ("contact", self.particles[:-1],
                                 {"long_name": "contact between this particle and the next"})
            data["bead_beta"] = ("contact", self.bead_beta, {"units": "N/m^1.5"})
        attrs = {"v0_nominal": float(self.v0_nominal), "stitching": str(self.stitching)}
        if self.striker_mass_kg is not None:
            attrs["striker_mass_kg"] = float(self.striker_mass_kg)
        prov = dict(self.provenance or {})
        attrs["provenance"] = _json(prov)
        for key, val in prov.items():
            if isinstance(val, (str, int, float, bool, np.generic)):
                attrs[f"provenance.{key}"] = val
        return xr.Dataset(data, coords=coords, attrs=attrs)

    @classmethod
    def from_xarray(cls, ds) -> "SurfaceMap":
        """A map from a Dataset made by :meth:`to_xarray` or opened from ``stitched.h5``'s ``/map`` group.

        Raises
        ------
        KeyError
            Naming a missing variable or coordinate.
        """
        for name in ("v", "striker_velocity_m_s", "positions_m", "masses_kg", "heavy"):
            if name not in ds.variables:
                raise KeyError(f"from_xarray: the Dataset has no {name!r} (variables: {sorted(ds.variables)})")
        v = ds["v"].transpose("repetition", "particle", "time")
        a = ds.attrs
        prov = json.loads(a["provenance"]) if "provenance" in a else {}
        bb = np.asarray(ds["bead_beta"].values, dtype=float) if "bead_beta" in ds.variables else None
        return cls(np.asarray(ds["time"].values, dtype=float), np.asarray(ds["particle"].values),
                   np.asarray(v.values), np.asarray(ds["positions_m"].values), np.asarray(ds["masses_kg"].values),
                   np.asarray(ds["heavy"].values, dtype=bool),
                   np.asarray(ds["striker_velocity_m_s"].transpose("repetition", "particle").values),
                   float(a["v0_nominal"]), float(a["striker_mass_kg"]) if "striker_mass_kg" in a else None, bb,
                   str(a.get("stitching", "rescaled")), np.asarray(ds["repetition"].values), None, prov)

    # ---- storage (ldvkit._h5map, re-exported by ldvkit.io.hdf5) -------------------------------------
    def save(self, path, *, provenance: dict | None = None):
        """Write the map to HDF5 (``/map``; :func:`ldvkit.io.hdf5.save_map`, atomic). Returns the path."""
        from ._h5map import save_map       # lazy: _h5map imports this module
        return save_map(self, path, provenance=provenance)

    @classmethod
    def load(cls, path) -> "SurfaceMap":
        """Read a map written by :meth:`save` (:func:`ldvkit.io.hdf5.load_map`)."""
        from ._h5map import load_map       # lazy: _h5map imports this module
        return load_map(path)

    # ---- from a simulation -------------------------------------------------------------------------
    @classmethod
    def from_result(cls, result, particles=None, t_window=None) -> "SurfaceMap":
        """Convert a :class:`sim.Result` to a one-repetition map (t = 0 at the impact).

        Parameters
        ----------
        result : sim.Result
        particles : sequence of int, optional
            1-based particle numbers to keep (default: all beads, and then the map's ``v`` is a view of
            ``result.v``: no copy; ``np.copy`` it to change one without the other).
        t_window : (float, float), optional, s
        """
        chain = result.chain
        idx = np.arange(chain.n_beads) if particles is None else np.asarray(particles, dtype=int) - 1
        if idx.size == 0 or idx.min() < 0 or idx.max() >= chain.n_beads:
            raise ValueError(f"particles must lie in 1..{chain.n_beads}, got {particles}")
        bb = np.asarray(chain.bead_beta, dtype=float)
        full = np.append(bb, np.nan)
        sel_bb = full[idx][:-1].copy()
        sel_bb[np.diff(idx) != 1] = np.nan
        v0 = result.v0 if result.v0 is not None else float("nan")
        striker = result.striker
        # the striker-bead 1 contact the simulation used, the first in contact order (sim refuses a striker
        # behind a left wall); None without a striker (an initial-velocity run)
        beta_s = None if striker is None else float(chain.contact_beta(striker)[0])
        # every bead: a view of result.v (no copy of the largest array; the map and the result share it)
        v = result.v[None] if particles is None else result.v[idx][None]
        m = cls(result.t, idx + 1, v, chain.positions[idx], chain.masses[idx], chain.heavy[idx],
                np.full((1, idx.size), v0), v0, None if striker is None else striker.mass, sel_bb, "simulation",
                np.array([1]), chain, {"source": "sim", "method": getattr(result, "method", None)}, beta_s)
        if t_window is not None:
            m = m.select(t_window=t_window)
        return m
