"""Property tests: readers fed mangled files either load the right numbers or raise ShotReadError at a line."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from ldvkit import Shot
from ldvkit.io import ShotReadError, read_records, write_shot
from ldvkit.io.api import format_keysight, format_picoscope, format_tektronix
from ldvkit.io.native import format_native

FORMATS = {"native": format_native, "keysight": format_keysight, "tektronix": format_tektronix,
           "picoscope": format_picoscope}
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

values = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def shots(draw):
    n = draw(st.integers(3, 25))
    t0 = draw(st.floats(-1e-3, 1e-3))
    dt = draw(st.sampled_from([1e-6, 2e-7, 4e-11, 1e-3]))
    a = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    b = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    t = t0 + np.arange(n) * dt
    assume(np.all(np.diff(t) > 0))
    return Shot(t, {"ldv": a, "trigger": b}, meta=dict(particle=1, repetition=1, ldv_channel="ldv",
                                                        trigger_channel="trigger"))


def data_start(fmt, lines):
    """Index of the first data line of a file written by ldvkit's writer."""
    if fmt == "native":
        return next(i for i, ln in enumerate(lines) if ln.startswith("time_s")) + 1
    if fmt == "keysight":
        return 2
    if fmt == "tektronix":
        return next(i for i, ln in enumerate(lines) if ln.startswith("TIME")) + 1
    return 3


def check(fmt, path, want_rows, shot, n_lines):
    """Load `path`; on success the data must equal `want_rows` of `shot` exactly (ms time: 1e-15)."""
    try:
        r = read_records(path)
    except ShotReadError as e:
        assert e.path == str(path)
        assert e.line is not None and 1 <= e.line <= n_lines + 1, str(e)
        return None
    assert len(r) == 1
    r = r[0]
    sel = slice(0, want_rows)
    vals = list(r.channels.values())
    np.testing.assert_array_equal(vals[0], shot.channels["ldv"][sel])
    np.testing.assert_array_equal(vals[1], shot.channels["trigger"][sel])
    np.testing.assert_allclose(r.time, shot.time[sel], rtol=1e-15 if fmt == "picoscope" else 0, atol=0)
    return r


@SETTINGS
@given(shot=shots(), fmt=st.sampled_from(sorted(FORMATS)), bom=st.booleans(), crlf=st.booleans())
def test_bom_and_crlf_load_exactly(tmp_path, shot, fmt, bom, crlf):
    text = FORMATS[fmt](shot)
    if crlf:
        text = text.replace("\n", "\r\n")
    raw = (b"\xef\xbb\xbf" if bom else b"") + text.encode()
    p = tmp_path / "f.csv"
    p.write_bytes(raw)
    r = check(fmt, p, shot.n_samples, shot, text.count("\n"))
    assert r is not None


@SETTINGS
@given(shot=shots(), fmt=st.sampled_from(sorted(FORMATS)), data=st.data())
def test_truncation_errors_or_loads_prefix(tmp_path, shot, fmt, data):
    text = FORMATS[fmt](shot)
    cut = data.draw(st.integers(0, len(text) - 1))
    mangled = text[:cut]
    p = tmp_path / "f.csv"
    p.write_text(mangled)
    lines = text.splitlines()
    start = data_start(fmt, lines)
    full = mangled.count("\n")              # complete lines kept
    rows = max(0, full - start)
    if not mangled.strip():
        with pytest.raises(ShotReadError, match="empty"):
            read_records(p)
        return
    r = check(fmt, p, rows, shot, mangled.count("\n") + 1)
    if r is not None:
        assert mangled.endswith("\n") and r.n_samples == rows and rows >= 1
    if not mangled.endswith("\n"):
        assert r is None                    # a cut line is never accepted


BAD_TOKENS = ["", "abc", "1.2.3", "--1", "1e", "nan", "NaN", "0x10", "1,5", "1;2", " ", "+-", "e5", "inf",
              "-Infinity", "9.9E37", "7", "-0.5", "1e-3"]


@SETTINGS
@given(shot=shots(), fmt=st.sampled_from(sorted(FORMATS)), token=st.sampled_from(BAD_TOKENS), data=st.data())
def test_cell_corruption(tmp_path, shot, fmt, token, data):
    text = FORMATS[fmt](shot)
    lines = text.splitlines()
    start = data_start(fmt, lines)
    row = data.draw(st.integers(0, shot.n_samples - 1))
    col = data.draw(st.integers(0, 2))
    cells = lines[start + row].split(",")
    cells[col] = token
    lines[start + row] = ",".join(cells)
    p = tmp_path / "f.csv"
    p.write_text("\n".join(lines) + "\n")
    try:
        r = read_records(p)[0]
    except ShotReadError as e:
        assert e.path == str(p) and e.line is not None
        if token in ("", "abc", "1.2.3", "--1", "1e", "nan", "NaN", "0x10", " ", "+-", "e5"):
            assert e.line == start + row + 1           # the corrupted line itself
            assert e.column == col + 1
        return
    # accepted: only tokens that are numbers; the corrupted cell reads as that number
    assert token not in ("", "abc", "1.2.3", "--1", "1e", "nan", "NaN", "0x10", "1,5", "1;2", " ", "+-", "e5")
    v = float(token)
    if abs(v) >= 9.9e37:
        v = math.copysign(math.inf, v)
    if fmt == "picoscope" and col == 0:
        v *= 1e-3
    got = [r.time, *r.channels.values()][col][row]
    assert got == pytest.approx(v, rel=1e-15) or got == v


@SETTINGS
@given(shot=shots(), fmt=st.sampled_from(sorted(FORMATS)), data=st.data())
def test_shuffled_time_is_an_error(tmp_path, shot, fmt, data):
    text = FORMATS[fmt](shot)
    lines = text.splitlines()
    start = data_start(fmt, lines)
    i = data.draw(st.integers(0, shot.n_samples - 2))
    j = data.draw(st.integers(i + 1, shot.n_samples - 1))
    a, b = lines[start + i].split(","), lines[start + j].split(",")
    a[0], b[0] = b[0], a[0]
    lines[start + i], lines[start + j] = ",".join(a), ",".join(b)
    p = tmp_path / "f.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ShotReadError, match="time") as e:
        read_records(p)
    assert e.value.line in (start + i + 1, start + i + 2, start + j + 1, start + j + 2)


@SETTINGS
@given(shot=shots())
def test_decimal_commas(tmp_path, shot):
    """A comma-separated file with decimal commas is refused; a localized PicoScope export is read."""
    p = tmp_path / "f.csv"
    text = format_native(shot)
    lines = text.splitlines()
    start = data_start("native", lines)
    assume(any("." in ln for ln in lines[start:]))
    lines[start:] = [ln.replace(".", ",") for ln in lines[start:]]
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ShotReadError) as e:
        read_records(p)
    assert e.value.line is not None and e.value.line > start
    pico = format_picoscope(shot).splitlines()
    loc = pico[:3] + [";".join(c.replace(".", ",") for c in ln.split(",")) for ln in pico[3:]]
    loc[0], loc[1] = loc[0].replace(",", ";"), loc[1].replace(",", ";")
    p.write_text("\n".join(loc) + "\n")
    check("picoscope", p, shot.n_samples, shot, len(loc))
    assert read_records(p)[0].meta.header["decimal"] == ","


def test_write_helpers_agree(tmp_path):
    s = Shot(np.arange(4) * 1e-6, {"a": np.ones(4), "b": np.zeros(4)}, meta=dict(ldv_channel="a",
                                                                               trigger_channel="b"))
    for fmt, f in FORMATS.items():
        p = write_shot(s, tmp_path / f"x_{fmt}.csv", format=fmt)[0]
        assert p.read_text() == f(s)


# real exports: (first data line, 0-based; separator; numeric columns, 0-based)
REAL = {"tek_tds1012b_F0000CH1.CSV": (0, ",", (3, 4)), "keysight_scope_0.csv": (2, ",", (0, 1, 2)),
        "rigol_DS1054Z-A.csv": (2, ",", (0, 1, 2, 3, 4)), "labview_short.lvm": (23, "\t", (1, 2)),
        "labview_with_comments.lvm": (23, "\t", (0, 1, 2, 3)), "tek_mso64_analog_waveform.csv": (14, ",", (0, 1))}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(REAL)), token=st.sampled_from(["", "abc", "1.2.3", "--1", "nan", "0x1", "e5"]),
       data=st.data())
def test_real_exports_with_a_bad_cell(instrument_samples, tmp_path, name, token, data):
    first, sep, cols = REAL[name]
    raw = (instrument_samples / name).read_bytes().decode("latin-1" if "comments" in name else "utf-8")
    lines = raw.splitlines(keepends=True)
    row = data.draw(st.integers(first, len(lines) - 1))
    col = data.draw(st.sampled_from(cols))
    body = lines[row].rstrip("\r\n")
    end = lines[row][len(body):]
    cells = body.split(sep)
    cells[col] = token
    lines[row] = sep.join(cells) + end
    p = tmp_path / name
    p.write_bytes("".join(lines).encode("latin-1" if "comments" in name else "utf-8"))
    with pytest.raises(ShotReadError) as e:
        read_records(p)
    assert (e.value.path, e.value.line, e.value.column) == (str(p), row + 1, col + 1)


def test_localized_picoscope_first_row_without_decimal_mark(tmp_path):
    """A ';' export whose first time value has no decimal mark ('1e-09') is still read with decimal commas."""
    p = tmp_path / "pico.csv"
    p.write_text("Time;Channel A;Channel B\n(ms);(V);(V)\n\n1e-09;0,5;-0,25\n0,001000001;0,75;0,125\n"
                 "0,002000001;1,5;2\n")
    s = read_records(p)[0]
    assert s.meta.header["decimal"] == ","
    np.testing.assert_allclose(s.time, [1e-12, 1.000001e-6, 2.000001e-6], rtol=1e-12)
    np.testing.assert_allclose(s.channels["Channel A"], [0.5, 0.75, 1.5])
