"""The ordered registry of shot file formats that detection walks.

Each :class:`Format` names one reader format and holds its detection, its reader and, where
ldvkit can write it, its writer and the names its reader gives the channels a writer puts first
(LDV, trigger).  Detection walks :data:`REGISTRY` in order: formats recognised from the raw bytes
(binary formats, magic numbers) first, then, on the decoded text, the text formats in the order
below; the first claim wins (``generic-csv`` is the last resort).  A new format is one module in
``ldvkit/io/formats/`` plus one entry here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .._common import load_text
from ..native import format_native, read_native
from . import generic, keysight, labview, lecroy, picoscope, rigol, siglent, tdms, tektronix, uff

__all__ = ["Format", "Source", "REGISTRY", "by_name", "Writer", "WRITERS", "writer"]


class Source:
    """One file being read: its path (as given), raw bytes (``.gz`` already inflated) and, on demand, its text."""

    def __init__(self, path, raw: bytes):
        self.path = str(path)
        self.raw = raw
        self._text = None

    @property
    def text(self) -> str:
        """Decoded text (:func:`ldvkit.io._common.load_text`: binary, empty or truncated text is refused)."""
        if self._text is None:
            self._text = load_text(self.path, self.raw)
        return self._text

    def head_lines(self) -> list[str]:
        """The first 40 lines of the first 4000 characters of the text (BOM removed), for detection."""
        head = self.text[:4000].lstrip("\ufeff")
        return head.splitlines()[:40]


@dataclass(frozen=True)
class Format:
    """One reader format.

    Attributes
    ----------
    name : str
        The format name (``Shot.meta.format``, ``ldvkit inspect``'s ``format``).
    read : callable
        ``read(source, **options) -> list[Shot]``.
    sniff : callable, optional
        ``sniff(raw: bytes, path: str) -> bool``: recognises the file from its raw bytes (binary formats).
    detect : callable, optional
        ``detect(lines: list[str]) -> bool``: recognises a text file from its first lines.
    binary : bool
        Read from the raw bytes (no text decoding).
    refusal : bool
        Recognised only to be refused with its reason and what to do instead (not a reader format).
    """

    name: str
    read: Callable
    sniff: Callable | None = None
    detect: Callable | None = None
    binary: bool = False
    refusal: bool = False


def _text_reader(fn):
    def read(src, **options):
        return fn(src.path, src.text, **options)
    return read


def _build():
    def native_detect(lines):
        for ln in lines:
            s = ln.strip()
            if not s.startswith("#"):
                return False
            if s[1:].strip().startswith("ldvkit_shot"):
                return True
        return False

    return [
        # recognised from the raw bytes
        Format("tdms", lambda src, **o: tdms.read_tdms(src.path, src.raw, **o), sniff=lambda raw, path: tdms.sniff(raw),
               binary=True),
        Format("polytec-svd", uff.read_polytec, sniff=uff.sniff_polytec, binary=True, refusal=True),
        Format("picoscope-psdata", picoscope.read_psdata, sniff=picoscope.sniff_psdata, binary=True, refusal=True),
        Format("uff58", uff.read_uff58, sniff=uff.sniff, binary=True),
        Format("lecroy-trc", lecroy.read_trc, sniff=lecroy.sniff_trc, binary=True),
        Format("tektronix-wfm", tektronix.read_tek_wfm, sniff=tektronix.sniff_wfm, binary=True),
        Format("tektronix-isf", tektronix.read_tek_isf, sniff=tektronix.sniff_isf, binary=True),
        Format("keysight-bin", keysight.read_bin, sniff=keysight.sniff_bin, binary=True),
        Format("rigol-bin", lambda src, **o: rigol.read_rigol_binary(src, "rigol-bin", **o), sniff=rigol.sniff_bin,
               binary=True),
        Format("rigol-wfm", lambda src, **o: rigol.read_rigol_binary(src, "rigol-wfm", **o), sniff=rigol.sniff_wfm,
               binary=True),
        Format("picoscope-mat", picoscope.read_mat, sniff=picoscope.sniff_mat, binary=True),
        # recognised from the text, in this order
        Format("native", lambda src, **o: read_native(src.path, src.text), detect=native_detect),
        Format("labview-lvm", _text_reader(labview.read_lvm), detect=labview.detect),
        Format("lecroy", _text_reader(lecroy.read_lecroy), detect=lecroy.detect),
        Format("tektronix-tds", _text_reader(tektronix.read_tektronix_tds), detect=tektronix.detect_tds),
        Format("keysight", _text_reader(keysight.read_keysight), detect=keysight.detect),
        Format("rigol", _text_reader(rigol.read_rigol), detect=rigol.detect),
        Format("siglent", _text_reader(siglent.read_siglent), detect=siglent.detect),
        Format("picoscope", _text_reader(picoscope.read_picoscope), detect=picoscope.detect),
        Format("tektronix-mso", _text_reader(tektronix.read_tektronix_mso), detect=tektronix.detect_mso),
        Format("generic-csv", _text_reader(generic.read_generic), detect=generic.detect),
    ]


#: Every reader format, in detection order.
REGISTRY: list[Format] = _build()


def by_name(name: str) -> Format:
    """The registry entry called `name` (KeyError when none)."""
    for f in REGISTRY:
        if f.name == name:
            return f
    raise KeyError(name)


@dataclass(frozen=True)
class Writer:
    """One writer format: the text it writes and the channel names its reader then reports.

    Attributes
    ----------
    name : str
        The ``write_shot(format=...)`` name.
    format : callable
        ``format(shot) -> str`` (one file), ``-> list[str]`` (one file per channel) when `per_channel`, or
        ``-> bytes`` when `binary`.
    reader : str
        The reader format that reads the file back.
    channel_name : callable or None
        i (0-based, LDV first) -> channel name; None for the native format (channels ``ldv``, ``trigger``).
    per_channel : bool
        One file per channel (Tektronix TDS).
    binary : bool
        A binary file (`format` returns bytes).
    suffix : str
        The file name ending the instrument gives the format (``.bin``, ``.uff``; ``.csv`` for the text ones).
    """

    name: str
    format: Callable
    reader: str
    channel_name: Callable | None = None
    per_channel: bool = False
    binary: bool = False
    suffix: str = ".csv"


def _build_writers():
    return [
        Writer("native", format_native, "native"),
        Writer("keysight", keysight.format_keysight, "keysight", lambda i: str(i + 1)),
        Writer("tektronix", tektronix.format_tektronix, "tektronix-mso", lambda i: f"CH{i + 1}"),
        Writer("tektronix-tds", tektronix.format_tektronix_tds, "tektronix-tds", lambda i: f"CH{i + 1}",
               per_channel=True),
        Writer("picoscope", picoscope.format_picoscope, "picoscope", picoscope._letter),
        Writer("keysight-bin", keysight.format_keysight_bin, "keysight-bin", lambda i: str(i + 1), binary=True,
               suffix=".bin"),
        Writer("uff58", uff.format_uff58, "uff58", uff.uff_channel_name, binary=True, suffix=".uff"),
    ]


#: Every writer format.
WRITERS: list[Writer] = _build_writers()


def writer(name: str) -> Writer:
    """The writer called `name` (KeyError when none)."""
    for w in WRITERS:
        if w.name == name:
            return w
    raise KeyError(name)
