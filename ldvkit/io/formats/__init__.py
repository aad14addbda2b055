"""Shot file formats: one module per instrument family (detection, reader, writer) and the ordered registry.

Each ``read_<format>(path, text, **options)`` returns a list of :class:`~ldvkit.shot.Shot` (one per
record) with time in seconds, channels named as the instrument names them and the raw header
key/values in ``meta.header``.  Units stated in the header are converted: time to s; ``mV``/``uV``
channels (PicoScope, any reader) to V, so every volt channel is in V (other units, ``A``, ``g``,
``Binary``, are kept as written).  A sample interval stated in the header is checked against the time
column (relative tolerance 1e-3); a stated record length against the number of rows.

Modules (one per family): :mod:`.tektronix`, :mod:`.keysight`, :mod:`.rigol`, :mod:`.siglent`,
:mod:`.picoscope`, :mod:`.lecroy`, :mod:`.generic`, :mod:`.labview`, :mod:`.tdms`, :mod:`.uff`; the
order in which detection tries them is :data:`REGISTRY` (:mod:`._registry`); :mod:`._binary` holds
what the binary readers share (quiet library calls, t = t0 + k dt axes).  The binary readers wrap
RigolWFM (Rigol, Tektronix, LeCroy, Keysight), pyuff (UFF58) and scipy.io (PicoScope MAT): their
parsers, not copies of them.

Channel names (those ``experiment.toml``'s ``[ldv] channel`` / ``[trigger] channel`` refer to):

=================  ==========================================================================
format             channel names
=================  ==========================================================================
tektronix-tds      the ``Source`` line (``CH1``, ``MATH``, ``REFA``); one file per channel
tektronix-mso      the column header (``CH1``, ``REF7``, ...); FastFrame: one record per frame
keysight           InfiniiVision: the first-row labels (``1``, ``2``); Infiniium: the title
                   (``Channel 2`` -> ``2``), one record per segment
rigol              ``CH1``.. (column header, a ``(V)`` suffix removed)
siglent            the ``Source`` line (``CH1``, ``CH2``), else the ``CHn:`` header prefixes
picoscope          ``Channel A``.. as written, localized too (``Kanal A``; surrounding spaces removed)
lecroy             ``Ampl``, ``Ampl1``.. (the column header; LeCroy CSV states no unit: V is assumed)
generic-csv        the column header (see :func:`read_generic`)
labview-lvm        the column names of the segment (unit from ``Y_Unit_Label``); channels with
                   ``Samples 0`` are left out and listed in ``meta.header["empty_channels"]``
tdms               the TDMS channel names (one record per group)
rigol-wfm/-bin     ``CH1``..``CH4`` (RigolWFM; logic channels are not read)
tektronix-wfm      ``CH1``, or the channel the waveform label names; FastFrame: one record per frame
tektronix-isf      the WFID's first field (``Ch2`` -> ``CH2``)
lecroy-trc         ``C1``..``C4`` (wave source); sequence mode: one record per segment
keysight-bin       the record labels (``1``..``4``); segmented: one record per segment
uff58              the dataset's ``id1`` string, else its response entity name; one record per point
picoscope-mat      ``Channel A``.. (the MAT variables ``A``..``H``)
=================  ==========================================================================

Not supported (a :class:`ShotReadError` names the file, line and what was expected): Rigol
alternate-trigger CSV (one time column per channel), LeCroy histogram/other non-waveform CSV.
"""
from ._util import time_factor
from .generic import read_generic
from .keysight import format_keysight, is_infiniium, read_keysight
from .labview import read_lvm
from .lecroy import read_lecroy
from .picoscope import format_picoscope, read_picoscope
from .rigol import read_rigol, rigol_layout, uniform_from_rounded
from .siglent import is_siglent, read_siglent
from .tdms import read_tdms
from .tektronix import format_tektronix, format_tektronix_tds, read_tektronix_mso, read_tektronix_tds, tds_paths
from ._registry import REGISTRY, Format, Source, by_name

__all__ = ["read_tektronix_tds", "read_tektronix_mso", "read_keysight", "read_rigol", "read_picoscope",
           "read_lecroy", "read_generic", "read_lvm", "read_tdms", "read_siglent", "time_factor", "rigol_layout",
           "is_infiniium", "is_siglent", "uniform_from_rounded", "REGISTRY", "Format", "Source", "by_name",
           "format_keysight", "format_tektronix", "format_tektronix_tds", "format_picoscope", "tds_paths"]
