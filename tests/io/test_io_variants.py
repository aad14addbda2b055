"""Layouts of instrument exports as different models and firmware write them.

Each fixture reproduces the LAYOUT of a real export found in a public repository (header lines,
separators, units rows, trailing commas, number formats), with synthetic numbers whose answer is
known; the docstring of each test names the model and where the layout was learned.  No third-party
file is copied.
"""

import pytest

from ldvkit.io import ShotReadError, read_shot


def _write(path, lines, *, crlf=False, encoding="utf-8"):
    end = "\r\n" if crlf else "\n"
    path.write_bytes((end.join(lines) + end).encode(encoding))
    return path


# ------------------------------------------------------------------------------------ Tektronix TDS/TBS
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


# ------------------------------------------------------------------------------------ Siglent


@pytest.mark.parametrize("fmt", ["tds", "keysight", "rigol"])
def test_values_beyond_named_columns_are_refused(tmp_path, fmt):
    """A value in a field the header does not name (a third data column) is an error naming the line and
    column, not silently left out; empty trailing fields are fine."""
    if fmt == "tds":
        lines = _tds_lines(12, 1e-6, 2, trailing=True)
        lines[7] = lines[7] + "0.5"
        line, col = 8, 6
    elif fmt == "keysight":
        lines = ["x-axis,1", "second,Volt"] + [f"{i}e-6,0.1," for i in range(8)]
        lines[5] = "3e-6,0.1,7.0"
        line, col = 6, 3
    else:
        lines = ["X,CH1,Start,Increment,", "Sequence,Volt,0,1e-6,"] + [f"{i},0.1," for i in range(8)]
        lines[4] = "2,0.1,0.2"
        line, col = 5, 3
    p = _write(tmp_path / "extra.csv", lines)
    with pytest.raises(ShotReadError, match=rf"extra\.csv, line {line}, column {col}: field {col} holds"):
        read_shot(p)
