"""Binary instrument files built for the tests: with the libraries' writers where they exist (pyuff for UFF58,
through the package's :mod:`ldvkit.io._writers`; scipy.io.savemat for PicoScope's MAT v4), else byte by byte from
the format specifications (Keysight AGxx ``.bin``, also the package's writer; Tektronix ``.isf``), so that the
readers are checked against files whose every number is known.
"""
from __future__ import annotations

import struct

import numpy as np

from ldvkit.io._writers import keysight_bin_bytes, uff58_bytes, uff58_set  # noqa: F401  (uff58_set: B.uff58_set)


# ------------------------------------------------------------------------------------ Keysight .bin (AGxx)
def keysight_bin(path, records, *, version="10", n_declared=None):
    """Write a Keysight/Agilent ``.bin`` with the package's writer (:func:`ldvkit.io._writers.keysight_bin_bytes`:
    the records' keys and the layout are documented there)."""
    path.write_bytes(keysight_bin_bytes(records, version=version, n_declared=n_declared))
    return path


# ------------------------------------------------------------------------------------ Tektronix .isf
def isf(path, codes, *, xincr=1e-6, xzero=-1e-4, pt_off=0, ymult=1e-3, yoff=0.0, yzero=0.0,
        wfid="Ch1, DC coupling, 1.0E-1 V/div, 1.0E-4 s/div, 1000 points, Sample mode", pt_fmt="Y", nr_pt=None,
        yunit="V", xunit="s", encdg="BIN"):
    """Write a Tektronix ``.isf``: ``:WFMPRE:`` preamble (long keywords) and ``:CURVE #<n><len>`` int16 MSB-first
    codes; volts = YZERO + YMULT (code - YOFF), t = XZERO + (k - PT_OFF) XINCR."""
    codes = np.asarray(codes, dtype=">i2")
    n = codes.size if nr_pt is None else nr_pt
    pre = (f":WFMPRE:BYT_NR 2;BIT_NR 16;ENCDG {encdg};BN_FMT RI;BYT_OR MSB;WFID \"{wfid}\";NR_PT {n};"
           f"PT_FMT {pt_fmt};XUNIT \"{xunit}\";XINCR {xincr:.6E};XZERO {xzero:.6E};PT_OFF {pt_off};YUNIT \"{yunit}\";"
           f"YMULT {ymult:.6E};YOFF {yoff:.6E};YZERO {yzero:.6E};:CURVE ")
    raw = codes.tobytes()
    ln = str(len(raw))
    path.write_bytes(pre.encode() + b"#" + str(len(ln)).encode() + ln.encode() + raw + b"\n")
    return path


# ------------------------------------------------------------------------------------ UFF58 (pyuff writer)
def uff58(path, sets):
    """Write dataset dicts (:func:`uff58_set`, the package's) with pyuff's writer."""
    path.write_bytes(uff58_bytes(sets))
    return path


# ------------------------------------------------------------------------------------ PicoScope MAT v4
def picoscope_mat(path, channels, *, t0, dt, length=None):
    """Write a PicoScope-style MAT v4 export (``A``, ``B``.. columns, ``Tstart``, ``Tinterval``, ``Length``)."""
    import scipy.io
    n = len(next(iter(channels.values())))
    m = {k: np.asarray(v, dtype=np.float64).reshape(-1, 1) for k, v in channels.items()}
    m.update(Tstart=np.array([[t0]]), Tinterval=np.array([[dt]]), Length=np.array([[n if length is None else length]]))
    scipy.io.savemat(str(path), m, format="4")
    return path


# ------------------------------------------------------------------------------------ Tektronix FastFrame .wfm
def tek_fastframe(path, single: bytes, n_frames: int, *, shift=100, frac_step=1e-3):
    """A WFM#002/003 FastFrame file made from a single-frame little-endian file (``single``).

    Frame k (0-based) holds frame 0's curve buffer with its data samples rolled by ``k * shift`` samples; its update
    spec has tt_offset 0.1 k and frac_sec frac_step k (so it triggered frac_step k s after frame 0).  Layout (WFM
    reference manual): static file info (N = n_frames - 1 at byte 72, curve-buffer offset at byte 16, bytes to EOF
    at byte 11), the waveform header, then N update specs (24 bytes) and N curve objects (30 bytes) just before
    the curve buffer, which holds the frames back to back.
    """
    assert single[:2] == b"\x0f\x0f" and single[3:7] == b"WFM#"
    to_eof, = struct.unpack("<i", single[11:15])
    bpp = single[15]
    curve_off, = struct.unpack("<i", single[16:20])
    # frame 0's curve object sits at the end of the waveform header; read its offsets from the parsed file
    import io
    from kaitaistruct import KaitaiStream
    from RigolWFM import tek
    raw = tek._TekWfm002Le(KaitaiStream(io.BytesIO(single)))
    c = raw.wfm_header.curve
    u = raw.wfm_header.update_spec
    stride = int(c.end_of_curve_buffer_offset)
    buf0 = single[curve_off:curve_off + stride]
    start, stop = int(c.data_start_offset), int(c.postcharge_start_offset)
    data0 = np.frombuffer(buf0[start:stop], dtype="<i2")
    frames = []
    for k in range(n_frames):
        d = np.roll(data0, k * shift).astype("<i2").tobytes()
        frames.append(buf0[:start] + d + buf0[stop:])
    n = n_frames - 1
    specs = b"".join(struct.pack("<Iddi", int(u.real_point_offset), 0.1 * k, float(u.frac_sec) + frac_step * k,
                                 int(u.gmt_sec)) for k in range(1, n_frames))
    curves = b"".join(struct.pack("<Iih5I", int(c.state_flags), 0, 0, int(c.precharge_start_offset), start, stop,
                                  int(c.postcharge_stop_offset), stride) for _ in range(n))
    head = bytearray(single[:curve_off])
    head[72:76] = struct.pack("<I", n)
    head[16:20] = struct.pack("<i", curve_off + 54 * n)
    head[11:15] = struct.pack("<i", to_eof + 54 * n + stride * n)
    out = bytes(head) + specs + curves + b"".join(frames) + single[curve_off + stride:]
    path.write_bytes(out)
    return path, data0
