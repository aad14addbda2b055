"""Layouts of instrument exports as different models and firmware write them.

Each fixture reproduces the LAYOUT of a real export found in a public repository (header lines,
separators, units rows, trailing commas, number formats), with synthetic numbers whose answer is
known; the docstring of each test names the model and where the layout was learned.  No third-party
file is copied.
"""

import pytest

from ldvkit.io import ShotReadError, read_shot
from _io_helpers import _tds_lines, _write


# ------------------------------------------------------------------------------------ Tektronix TDS/TBS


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
