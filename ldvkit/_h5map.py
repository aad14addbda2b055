"""HDF5 storage of a SurfaceMap (the ``/map`` group of ``stitched.h5``) and the shared HDF5 plumbing.

This is the surface layer's storage: :meth:`ldvkit.surface.SurfaceMap.save` / ``load`` call it, and
:mod:`ldvkit.io.hdf5` re-exports :func:`save_map` / :func:`load_map` beside its ShotSet layout
(the layout of both is described there).  It never imports :mod:`ldvkit.io`.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path

import numpy as np

from ._files import atomic_path
from ._version import __version__
from .surface import SurfaceMap

__all__ = ["FORMAT_VERSION", "save_map", "load_map"]

#: Version of the layout written here; readers refuse files of a newer version.
FORMAT_VERSION = 1

def _version() -> str:
    return __version__


def _json(obj) -> str:
    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, Path):
            return str(o)
        if isinstance(o, (set, frozenset)):
            return sorted(o)
        return repr(o)
    return json.dumps(obj, default=default, allow_nan=True)


def _resolve(p) -> Path:
    return Path(os.path.abspath(os.path.expanduser(str(p)))).resolve()


def _input_paths(obj) -> set:
    """Resolved paths that `obj` (ShotSet, Processed, SurfaceMap, shots) was read from."""
    out = set()
    folder = getattr(obj, "folder", None)
    exp = getattr(obj, "experiment", None)
    if exp is not None and getattr(exp, "source", None):
        out.add(_resolve(exp.source))
    if getattr(obj, "loaded_from", None):
        out.add(_resolve(obj.loaded_from))
    shots = getattr(obj, "shots", None)
    if shots is None and isinstance(obj, (list, tuple)):
        shots = obj
    for s in shots or []:
        src = getattr(getattr(s, "meta", None), "source", None)
        if not src:
            continue
        for part in str(src).split("+"):
            part = part.split("#")[0]
            out.add(_resolve(Path(folder) / part if folder and not os.path.isabs(part) else part))
    out |= _provenance_paths(getattr(obj, "provenance", None) or {})
    return out


def _provenance_paths(prov: dict) -> set:
    """Existing files named by a provenance's ``source``/``experiment``/``input(s)`` entries."""
    out = set()
    for key in ("source", "experiment", "input", "inputs", "loaded_from"):
        val = prov.get(key)
        vals = val if isinstance(val, (list, tuple)) else [val]
        for v in vals:
            if isinstance(v, (str, Path)) and v and os.path.exists(str(v)) and os.path.isfile(str(v)):
                out.add(_resolve(v))
    return out


def _check_target(path, inputs) -> Path:
    target = _resolve(path)
    protected = set(inputs)
    if target in protected:
        raise ValueError(f"refusing to write {path}: it was read as input ({target}); choose another output path")
    if target.exists():
        for p in protected:
            try:
                if p.exists() and os.path.samefile(p, target):
                    raise ValueError(f"refusing to write {path}: it is the input file {p}")
            except OSError:
                continue
        if target.is_dir():
            raise ValueError(f"refusing to write {path}: it is a folder")
        import h5py  # lazy: h5py (~0.2 s) only when a file is written or read (`import ldvkit.io` stays light)
        if not h5py.is_hdf5(str(target)):
            raise ValueError(f"refusing to overwrite {path}: it exists and is not an HDF5 file")
    return target


def _atomic_h5(target: Path, write):
    import h5py  # lazy: h5py (~0.2 s) only when a file is written or read (`import ldvkit.io` stays light)
    with atomic_path(target) as tmp, h5py.File(tmp, "w") as f:
        write(f)
    return target


def _root_attrs(f, kind):
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["ldvkit_version"] = _version()
    f.attrs["kind"] = kind
    f.attrs["created_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _check_version(f, path, group):
    ver = f.attrs.get("format_version", None)
    if group in f:
        ver = f[group].attrs.get("format_version", ver)
    if ver is None:
        raise ValueError(f"{path}: no format_version attribute; not an ldvkit HDF5 file")
    if int(ver) > FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {int(ver)} is newer than this ldvkit reads ({FORMAT_VERSION}); "
                         f"upgrade ldvkit")


# ---------------------------------------------------------------------------------------------------
# SurfaceMap
# ---------------------------------------------------------------------------------------------------
def save_map(surface_map: SurfaceMap, path, *, provenance: dict | None = None) -> Path:
    """Write a SurfaceMap to ``path`` (group ``/map``), atomically.

    Parameters
    ----------
    surface_map : SurfaceMap
    path : str or Path
        Output file (``stitched.h5``); an existing HDF5 file is replaced, anything else refused.
    provenance : dict, optional
        Entries added to the map's provenance in the file (the map itself is not modified).

    Returns
    -------
    Path
        The resolved path written.

    Raises
    ------
    ValueError
        When `path` was read as input, is a folder or an existing non-HDF5 file.

    Notes
    -----
    The group carries HDF5 dimension scales (``repetition``, ``particle``, ``time``, ``contact``; see
    :func:`_dimension_scales`), so ``xarray.open_dataset(path, engine="h5netcdf", group="map")`` opens it
    with its coordinates, as :meth:`SurfaceMap.to_xarray` builds it in memory.

    Every dataset is stored contiguous and uncompressed (names, shapes, dtypes and attributes as in
    :mod:`ldvkit.io.hdf5`'s layout; readers see no difference).  Measured velocities are noisy float64
    that compression barely shrinks: on the 300-particle x 3-repetition x 39,605-sample bench map
    (0.285 GB) gzip level 4 in h5py's automatic (1, 10, 1238) chunks, as written before, took 18-30 s
    for a file 4.7 % smaller; gzip 1 with shuffle ~15 s for 13 % smaller; lzf with shuffle ~8 s for
    8.6 % smaller; uncompressed 0.2 s (``benchmarks/bench_figures_memory.py``).  The file is about the
    map's float64 size (plus the small datasets); maps with many missing (all-NaN) traces would have
    compressed better, and are no larger than a full map now.  Memory: ``v`` is written from the map's
    own array, no copy is made.
    """
    m = surface_map
    prov = dict(m.provenance or {})
    if provenance:
        prov.update(provenance)
    target = _check_target(path, _input_paths(m) | _provenance_paths(prov))

    def write(f):
        _root_attrs(f, "surface_map")
        g = f.create_group("map")
        g.attrs["format_version"] = FORMAT_VERSION
        g.attrs["ldvkit_version"] = _version()
        g.attrs["v0_nominal"] = float(m.v0_nominal)
        if m.striker_mass_kg is not None:
            g.attrs["striker_mass_kg"] = float(m.striker_mass_kg)
        g.attrs["stitching"] = str(m.stitching)
        g.attrs["provenance"] = _json(prov)
        for key, val in prov.items():       # readable copies of simple entries
            if isinstance(val, (str, int, float, bool, np.generic)) and not isinstance(val, np.ndarray):
                g.attrs[f"provenance.{key}"] = val
        for name, data, unit in (("t", m.t, "s"), ("particles", m.particles, ""), ("v", m.v, "m/s"),
                                 ("positions_m", m.positions_m, "m"), ("masses_kg", m.masses_kg, "kg"),
                                 ("heavy", np.asarray(m.heavy, dtype=bool), ""),
                                 ("striker_velocity_m_s", m.striker_velocity_m_s, "m/s"),
                                 ("repetitions", m.repetitions, "")):
            ds = g.create_dataset(name, data=np.asarray(data))       # contiguous, uncompressed: see Notes
            if unit:
                ds.attrs["units"] = unit
        if m.bead_beta is not None:
            g.create_dataset("bead_beta", data=np.asarray(m.bead_beta, dtype=float)).attrs["units"] = "N/m^1.5"
        ch = m.chain
        if ch is not None and hasattr(ch, "radii"):
            c = g.create_group("chain")
            c.create_dataset("radii", data=np.asarray(ch.radii, dtype=float)).attrs["units"] = "m"
            c.create_dataset("masses", data=np.asarray(ch.masses, dtype=float)).attrs["units"] = "kg"
            mat = ch.material
            c.attrs["E"], c.attrs["nu"], c.attrs["rho"] = float(mat.E), float(mat.nu), float(mat.rho)
            c.attrs["wall_left"], c.attrs["wall_right"] = bool(ch.wall_left), bool(ch.wall_right)
            if getattr(ch, "name", None):
                c.attrs["name"] = str(ch.name)
        _dimension_scales(g, m)

    return _atomic_h5(target, write)


#: Dimension scales of ``/map`` (netCDF-4 / xarray dimensions): name -> (values of the map, units, long name).
DIMENSIONS = {"repetition": ("repetitions", "", "repetition number"),
              "particle": ("particles", "", "particle number, 1-based from the struck end"),
              "time": ("t", "s", "time after the impact")}

#: The dimensions of every dataset of ``/map`` (and of ``/map/chain``).
DATASET_DIMS = {"t": ("time",), "particles": ("particle",), "repetitions": ("repetition",),
                "v": ("repetition", "particle", "time"), "positions_m": ("particle",), "masses_kg": ("particle",),
                "heavy": ("particle",), "striker_velocity_m_s": ("repetition", "particle"), "bead_beta": ("contact",)}


def _dimension_scales(g, m):
    """Add HDF5 dimension scales to the ``/map`` group ``g`` so netCDF-4 readers see named dimensions.

    New datasets ``repetition``, ``particle``, ``time`` (copies of ``repetitions``, ``particles``, ``t``,
    made dimension scales), ``contact`` (the first particle of each ``bead_beta`` contact) and
    ``chain/bead`` (1..n_beads) are attached to every dataset's axes; ``v`` gets a CF ``coordinates``
    attribute naming its per-particle coordinates.  Nothing that was written before changes: the existing
    datasets keep their names, shapes, dtypes, values and attributes (attaching adds only the HDF5
    ``DIMENSION_LIST`` / ``REFERENCE_LIST`` attributes).  Then
    ``xarray.open_dataset(path, engine="h5netcdf", group="map")`` opens the map with its coordinates.
    """
    scales = {}
    for dim, (src, unit, long_name) in DIMENSIONS.items():
        ds = g.create_dataset(dim, data=np.asarray(g[src][()]))
        if unit:
            ds.attrs["units"] = unit
        ds.attrs["long_name"] = long_name
        ds.make_scale(dim)
        scales[dim] = ds
    if "bead_beta" in g:
        ds = g.create_dataset("contact", data=np.asarray(m.particles[:-1], dtype=np.int64))
        ds.attrs["long_name"] = "contact between this particle and the next"
        ds.make_scale("contact")
        scales["contact"] = ds
    for name, dims in DATASET_DIMS.items():
        if name not in g:
            continue
        for axis, dim in enumerate(dims):
            g[name].dims[axis].attach_scale(scales[dim])
    g["v"].attrs["coordinates"] = "positions_m masses_kg heavy"
    if "chain" in g:
        c = g["chain"]
        bead = c.create_dataset("bead", data=np.arange(1, c["radii"].shape[0] + 1, dtype=np.int64))
        bead.attrs["long_name"] = "bead number, 1-based"
        bead.make_scale("bead")
        for name in ("radii", "masses"):
            c[name].dims[0].attach_scale(bead)


def _req(g, name, path):
    if name not in g:
        raise KeyError(f"{path}: dataset {g.name.rstrip('/')}/{name} is missing")
    return g[name][()]


def load_map(path) -> SurfaceMap:
    """Read a SurfaceMap written by :func:`save_map` (or the ``/map`` group of ``stitched.h5``).

    Returns
    -------
    SurfaceMap
        With ``chain`` rebuilt as a :class:`sim.Chain` when the file holds one.

    Raises
    ------
    ValueError
        For a file without ``/map``, without a format version, or of a newer format.
    KeyError
        Naming a missing dataset.
    """
    import h5py  # lazy: h5py (~0.2 s) only when a file is written or read (`import ldvkit.io` stays light)
    path = Path(path)
    with h5py.File(path, "r") as f:
        if "map" not in f:
            raise ValueError(f"{path}: no /map group (groups: {sorted(f.keys())}); not a stitched map file")
        _check_version(f, path, "map")
        g = f["map"]
        a = g.attrs
        prov = json.loads(a["provenance"]) if "provenance" in a else {}
        prov["loaded_from"] = str(_resolve(path))
        bb = g["bead_beta"][()] if "bead_beta" in g else None
        chain = None
        if "chain" in g:
            try:
                import sim  # lazy: sim (~0.06 s) only when a stored chain is rebuilt
                c = g["chain"]
                chain = sim.Chain(c["radii"][()], material=sim.Material(float(c.attrs["E"]), float(c.attrs["nu"]),
                                                                        float(c.attrs["rho"])),
                                  wall_left=bool(c.attrs["wall_left"]), wall_right=bool(c.attrs["wall_right"]),
                                  masses=c["masses"][()], name=c.attrs.get("name", None))
            except ImportError:
                chain = None
        m = SurfaceMap(_req(g, "t", path), _req(g, "particles", path), _req(g, "v", path),
                       _req(g, "positions_m", path), _req(g, "masses_kg", path), _req(g, "heavy", path),
                       _req(g, "striker_velocity_m_s", path), float(a["v0_nominal"]),
                       float(a["striker_mass_kg"]) if "striker_mass_kg" in a else None, bb,
                       str(a.get("stitching", "rescaled")),
                       g["repetitions"][()] if "repetitions" in g else None, chain, prov)
    return m
