"""summary.json: the report's machine-readable contract (DESIGN.md, "ldvkit report FOLDER -o OUT").

:func:`shot_entries` turns the alignment records (and the files that could not be read at all)
into the ``shots`` list; :func:`json_safe` makes any nested result JSON-clean (numpy scalars and
arrays to Python, NaN and infinities to null) so the file is strict JSON.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["SHOT_KEYS", "shot_entries", "json_safe", "write_json"]

#: Keys of each ``shots`` entry, in order.
SHOT_KEYS = ("file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s")


def _num(x):
    if x is None:
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _int(x):
    if x is None:
        return None
    try:
        return int(x)
    except (TypeError, ValueError):
        return None


def shot_entries(records, errors=()) -> list[dict]:
    """The ``shots`` list: one entry per alignment record, then one per unreadable file.

    Parameters
    ----------
    records : list of dict
        ``ldvkit.align.process(...).records``: keys ``file, particle, repetition, status, reason,
        impact_time_s, striker_velocity_m_s`` (extra keys such as ``flags`` are kept).
    errors : list of (file, reason)
        Files listed for reading that could not be read at all (``ShotSet.errors``); each becomes
        a rejected entry with unknown particle/repetition unless the reason tuple carries them.

    Returns
    -------
    list of dict
    """
    out = []
    for r in records:
        status = str(r.get("status", "rejected"))
        if status not in ("ok", "rejected"):
            raise ValueError(f"record for {r.get('file')!r} has status {status!r}; expected 'ok' or 'rejected'")
        e = {"file": None if r.get("file") is None else str(r.get("file")),
             "particle": _int(r.get("particle")), "repetition": _int(r.get("repetition")),
             "status": status,
             "reason": None if status == "ok" else str(r.get("reason") or "rejected (no reason given)"),
             "impact_time_s": _num(r.get("impact_time_s")),
             "striker_velocity_m_s": _num(r.get("striker_velocity_m_s"))}
        for k, v in r.items():
            if k not in e:
                e[k] = json_safe(v)
        out.append(e)
    seen = {e["file"] for e in out}
    for item in errors:
        file, reason = item[0], item[1]
        if str(file) in seen:
            continue
        out.append({"file": str(file), "particle": None, "repetition": None, "status": "rejected",
                    "reason": f"unreadable: {reason}", "impact_time_s": None, "striker_velocity_m_s": None})
    return out


def json_safe(obj):
    """A copy of ``obj`` that :func:`json.dumps` accepts with ``allow_nan=False``."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(obj, path) -> None:
    """Write ``json_safe(obj)`` to ``path`` atomically (:func:`ldvkit._files.atomic_write`)."""
    from .._files import atomic_write
    atomic_write(path, json.dumps(json_safe(obj), indent=1, allow_nan=False) + "\n")
