"""Writers of instrument-style files (Keysight CSV and ``.bin``, Tektronix, PicoScope, UFF58) for round trips,
synthetic data (``ldvkit synth --format``) and the tests' binary files.

The writers live with their formats (:mod:`ldvkit.io.formats.keysight`, ``.tektronix``, ``.picoscope``,
``.uff``); this module keeps their historical names and the channel naming table.

Every writer puts the LDV channel first and the trigger channel second (then any other channels,
in the shot's order) and names them as the instrument would:

=============  =======================  ===========================================================
format         channel names            layout
=============  =======================  ===========================================================
keysight       ``1``, ``2``, ...        ``x-axis,1,2`` / ``second,Volt,Volt`` then data
tektronix      ``CH1``, ``CH2``, ...    4/5/6-series MSO CSV (key,value header, ``TIME,CH1,CH2``),
                                        one file per shot
tektronix-tds  ``CH1``, ``CH2``, ...    TDS/TBS one file per channel: ``F0000.CSV`` is written as
                                        ``F0000CH1.CSV``, ``F0000CH2.CSV`` (LDV first); metadata in
                                        columns 1-2, time and value in columns 4-5
picoscope      ``Channel A``, ...       ``Time,Channel A,Channel B`` / ``(ms),(V),(V)``, blank line
keysight-bin   ``1``, ``2``, ...        Keysight/Agilent ``.bin`` (AG10): one float32 waveform record
                                        per channel, x_origin / x_increment from the time axis
uff58          ``Vib``, ``Ref1``,       UFF58b: one binary dataset per channel; ``Ref1`` (the trigger)
               ``Ch3``, ...             is the reference DOF the others name (one record on reading)
=============  =======================  ===========================================================

Over-range samples (+-inf) are written as the instrument writes them: ``9.9E37`` (Keysight,
Tektronix) or ``∞`` (PicoScope).  Values are the shortest text that reads back to the same float64;
PicoScope time is written in ms, so it round-trips to about 1e-16 s relative, not bit-exactly.
"""
from __future__ import annotations

from .formats._registry import WRITERS
from .formats._util import ordered_channels, write_bytes, write_text
from .formats.keysight import format_keysight, format_keysight_bin, keysight_bin_bytes
from .formats.picoscope import format_picoscope
from .formats.tektronix import format_tektronix, format_tektronix_tds, tds_paths
from .formats.uff import format_uff58, uff58_bytes, uff58_set

__all__ = ["write_text", "write_bytes", "ordered_channels", "CHANNEL_NAMES", "format_keysight", "format_tektronix",
           "format_picoscope", "format_tektronix_tds", "tds_paths", "format_keysight_bin", "keysight_bin_bytes",
           "format_uff58", "uff58_bytes", "uff58_set"]

#: Channel naming of each instrument writer: i (0-based, LDV first) -> name.
CHANNEL_NAMES = {w.name: w.channel_name for w in WRITERS if w.channel_name is not None}
