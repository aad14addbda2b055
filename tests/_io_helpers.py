"""Helpers shared by the reader tests in tests/io/ (one copy: the vendor files used to repeat them).

``SAMPLES`` is the real instrument exports' folder (``../shared/instrument_samples``; the ``samples`` fixture in
tests/io/conftest.py skips a test when it is absent).
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ldvkit.io import ShotReadError, read_records

SAMPLES = Path(__file__).resolve().parents[1] / ".." / "shared" / "instrument_samples"


def _uniform(s, t0, dt):
    """The time axis is t0 + k dt exactly as the header states (not a library's time array)."""
    np.testing.assert_allclose(s.time, t0 + np.arange(s.n_samples) * dt, rtol=0, atol=1e-9 * abs(dt))


def _refused(path, match):
    with pytest.raises(ShotReadError, match=match) as e:
        read_records(path)
    assert str(path) in str(e.value)
    return e.value


def _write(path, lines, *, crlf=False, encoding="utf-8"):
    end = "\r\n" if crlf else "\n"
    path.write_bytes((end.join(lines) + end).encode(encoding))
    return path


def _inspect(path):
    r = subprocess.run([sys.executable, "-m", "ldvkit", "inspect", str(path), "--json"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr + r.stdout
    return [json.loads(x) for x in r.stdout.splitlines() if x.strip()]


def _tds_lines(n, dt, trig, source="CH1", vunit="V", trailing=False):
    """TDS1000/2000/TBS1000 CSV: 18 metadata rows in columns 1-2 (3rd empty), time/value in 4-5."""
    meta = [("Record Length", f"{n:.6e}"), ("Sample Interval", f"{dt:.6e}"), ("Trigger Point", f"{trig:.12e}"),
            ("", ""), ("", ""), ("", ""), ("Source", source), ("Vertical Units", vunit),
            ("Vertical Scale", "5.000000e-01"), ("Vertical Offset", "0.000000e+00"), ("Horizontal Units", "s"),
            ("Horizontal Scale", "1.000000e-05"), ("Pt Fmt", "Y"), ("Yzero", "0.000000e+00"),
            ("Probe Atten", "1.000000e+00"), ("Model Number", "TBS1052B"), ("Serial Number", "C012345"),
            ("Firmware Version", "FV:v4.00")]
    out = []
    for i in range(n):
        k, v = meta[i] if i < len(meta) else ("", "")
        t = (i - trig) * dt
        out.append(f"{k},{v},,{t: .12f},{0.01 * i:.5f}" + ("," if trailing else ""))
    return out
