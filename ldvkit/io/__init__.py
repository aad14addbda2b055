"""Shot file input/output: native ldvkit CSV, instrument exports, LabVIEW LVM, TDMS, shot folders.

Public API
----------
detect_format(path) -> str
read_records(path_or_paths, *, format=None, columns=None, **options) -> list[Shot]
read_shot(path_or_paths, *, format=None, record=None, columns=None, **options) -> Shot
write_shot(shot, path, *, format="native", digits=None) -> list[Path]
    formats: native, keysight, tektronix (4/5/6-series MSO CSV, one file), tektronix-tds (one file per
    channel, all paths returned, LDV first), picoscope
read_folder(folder, *, progress=False, **options) -> ShotSet
ShotReadError(ValueError) with .path, .line, .column
save_map / load_map, save_shotset / load_shotset: versioned HDF5 (:mod:`ldvkit.io.hdf5`)
CHANNEL_NAMES: per writer format, i (0-based, LDV first) -> the channel name its reader reports

Reader formats: native, tektronix-tds, tektronix-mso, keysight, rigol, siglent, picoscope, lecroy,
generic-csv, labview-lvm, tdms (npTDMS optional); binary: rigol-wfm, rigol-bin, tektronix-wfm,
tektronix-isf, lecroy-trc, keysight-bin (RigolWFM), uff58 (pyuff), picoscope-mat (scipy.io).
PicoScope ``.psdata`` and Polytec ``.svd``/``.pvd`` are refused with what to export instead.
Over-range values (+-Infinity, |x| >= 9.9e37) load as +-inf, so ``Shot.saturated`` is True.

See :mod:`ldvkit.io.native` (native layout), :mod:`ldvkit.io.formats` (one module per instrument
family: detection, reader, writer; the ordered registry detection walks, and the channel names),
:mod:`ldvkit.io._writers` (the writers' historical names) and :mod:`ldvkit.io.folder` (folder and
manifest rules).
"""
from ._common import OVER_RANGE, ShotReadError
from .api import FORMATS, WRITE_FORMATS, detect_format, read_records, read_shot, write_shot
from .folder import read_folder, read_manifest
from ._writers import CHANNEL_NAMES
from .hdf5 import load_map, load_shotset, save_map, save_shotset

__all__ = ["ShotReadError", "OVER_RANGE", "FORMATS", "WRITE_FORMATS", "CHANNEL_NAMES", "detect_format",
           "read_records", "read_shot", "write_shot", "read_folder", "read_manifest",
           "save_map", "load_map", "save_shotset", "load_shotset"]
