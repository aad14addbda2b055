"""NI TDMS files (optional npTDMS): detection and reader."""
from __future__ import annotations

import io

import numpy as np

from ...shot import Shot
from .._common import OVER_RANGE, ShotReadError
from ._util import _meta, time_factor


# ---------------------------------------------------------------------------------------- TDMS
_TDMS_TIME_NAMES = ("time", "time_s", "t", "zeit", "time (s)")

def read_tdms(path, raw: bytes, **options) -> list[Shot]:
    """NI TDMS file (needs the optional ``npTDMS`` package): one record per group with channels.

    Every channel of a group must share length, ``wf_increment`` and ``wf_start_offset``;
    t = wf_start_offset + n * wf_increment.  A group without waveform timing may instead hold a time
    channel (named ``Time``, ``time_s``, ``t`` or ``Zeit``; seconds unless its ``unit_string`` says
    otherwise), which then is the time axis.  Units from ``unit_string`` (V when absent).
    """
    try:
        from nptdms import TdmsFile  # lazy: npTDMS is optional (the tdms extra)
    except ImportError as e:
        raise ShotReadError(path, "reading TDMS needs the optional npTDMS package "
                                  "(pip install 'ldvkit[tdms]')") from e
    try:
        f = TdmsFile.read(io.BytesIO(raw))
    except Exception as e:      # npTDMS raises assorted errors on damaged files
        raise ShotReadError(path, f"not a readable TDMS file ({type(e).__name__}: {e})") from e
    groups = [g for g in f.groups() if len(g.channels())]
    if not groups:
        raise ShotReadError(path, "TDMS file holds no group with channels")
    shots = []
    for k, g in enumerate(groups, start=1):
        chans, units = {}, {}
        n = dt = t0 = None
        t = None
        clist = list(g.channels())
        if not any("wf_increment" in c.properties for c in clist):
            tc = next((c for c in clist if c.name.strip().lower() in _TDMS_TIME_NAMES), None)
            if tc is None:
                raise ShotReadError(path, f"group {g.name!r} channel {clist[0].name!r} has no wf_increment property "
                                          "and the group has no time channel (expected waveform timing, or a "
                                          f"channel named one of {', '.join(_TDMS_TIME_NAMES)})")
            tf = time_factor(str(tc.properties.get("unit_string", "s")) or "s", path)
            t = np.asarray(tc[:], dtype=np.float64) * tf
            if not np.all(np.isfinite(t)) or (t.size > 1 and not np.all(np.diff(t) > 0)):
                raise ShotReadError(path, f"group {g.name!r} time channel {tc.name!r} is not finite and strictly "
                                          "increasing, expected a time axis")
            n = t.size
            clist = [c for c in clist if c is not tc]
        for c in clist:
            p = c.properties
            a = np.asarray(c[:], dtype=np.float64)
            if t is not None:
                if a.size != n:
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has {a.size} samples, expected "
                                              f"{n} like the time channel")
            else:
                if "wf_increment" not in p:
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has no wf_increment property "
                                              "(expected waveform timing like the other channels)")
                c_dt, c_t0 = float(p["wf_increment"]), float(p.get("wf_start_offset", 0.0))
                if n is None:
                    n, dt, t0 = a.size, c_dt, c_t0
                elif (a.size, c_dt, c_t0) != (n, dt, t0):
                    raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has {a.size} samples, "
                                              f"wf_increment {c_dt!r}, wf_start_offset {c_t0!r}; expected {n}, "
                                              f"{dt!r}, {t0!r} like the first channel")
            if np.isnan(a).any():
                raise ShotReadError(path, f"group {g.name!r} channel {c.name!r} has NaN at sample "
                                          f"{int(np.argmax(np.isnan(a)))}, expected numbers")
            big = np.abs(a) >= OVER_RANGE
            a[big] = np.copysign(np.inf, a[big])
            chans[c.name] = a
            units[c.name] = str(p.get("unit_string", "V")) or "V"
        if not chans:
            raise ShotReadError(path, f"group {g.name!r} holds only its time channel, expected data channels too")
        if t is None:
            if not dt > 0:
                raise ShotReadError(path, f"group {g.name!r}: wf_increment {dt!r}, expected a positive interval")
            t = t0 + np.arange(n) * dt
        header = {"group": g.name, **{f"{g.name}/{key}": str(v) for key, v in g.properties.items()}}
        meta = _meta(path, "tdms", header, k, len(groups))
        shots.append(Shot(t, chans, units, meta))
    return shots


def sniff(raw: bytes) -> bool:
    """TDMS lead-in tag ``TDSm``."""
    return raw[:4] == b"TDSm"
