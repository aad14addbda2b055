"""Binary instrument files built for the tests: with the libraries' writers where they exist (pyuff for UFF58,
scipy.io.savemat for PicoScope's MAT v4), else byte by byte from the format specifications (Keysight AGxx
``.bin``, Tektronix ``.isf``), so that the readers are checked against files whose every number is known.
"""
from __future__ import annotations

import struct

import numpy as np


# ------------------------------------------------------------------------------------ Keysight .bin (AGxx)
def keysight_bin(path, records, *, version="10", n_declared=None):
    """Write a Keysight/Agilent ``.bin``.

    records : list of dict with ``label``, ``data`` (float32 values), ``x_origin``, ``x_increment`` and optionally
        ``segment`` (0), ``time_tag`` (0.0), ``waveform_type`` (1 normal, 2 peak detect, 6 logic), ``y_units`` (1 V),
        ``x_units`` (2 s), ``buffers`` (list of (buffer_type, bytes_per_point, bytes)) to override the one float32
        buffer.
    Layout: file header ``AG10`` + u4 file size + u4 n_waveforms; per waveform a 140-byte header (u4 size, u4 type,
    u4 n_buffers, u4 n_pts, u4 count, f4 x_display_range, f8 x_display_origin, f8 x_increment, f8 x_origin,
    u4 x_units, u4 y_units, 16s date, 16s time, 24s frame, 16s label, f8 time_tag, u4 segment_index), then per
    buffer a 12-byte header (u4 size, u2 buffer_type, u2 bytes_per_point, u4 buffer_size) and the data.
    """
    body = b""
    for r in records:
        data = np.asarray(r.get("data", []), dtype="<f4")
        bufs = r.get("buffers") or [(1, 4, data.tobytes())]
        n_pts = int(r.get("n_pts", data.size))
        hdr = struct.pack("<IIIIIfddd II16s16s24s16sdI", 140, int(r.get("waveform_type", 1)), len(bufs), n_pts, 1,
                          float(n_pts * r["x_increment"]), float(r["x_origin"]), float(r["x_increment"]),
                          float(r["x_origin"]), int(r.get("x_units", 2)), int(r.get("y_units", 1)),
                          b"15 DEC 2026", b"06:00:00:00", b"DSO-X 1102G:CN00000000", r["label"].encode(),
                          float(r.get("time_tag", 0.0)), int(r.get("segment", 0)))
        assert len(hdr) == 140
        body += hdr
        for btype, bpp, raw in bufs:
            body += struct.pack("<IHHI", 12, btype, bpp, len(raw)) + raw
    n = len(records) if n_declared is None else n_declared
    size = 12 + len(body)
    data = b"AG" + version.encode() + struct.pack("<II", size, n) + body
    path.write_bytes(data)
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
def uff58_set(data, *, dt, t0=0.0, node=1, direction=3, id1="Vib", unit="m/s", spec=11, func_type=1, binary=0,
              rsp_ent_name="point", ref_node=0, ref_dir=0):
    """One UFF58 dataset dict for pyuff (real double data, evenly spaced); `ref_node`/`ref_dir` the reference DOF
    (0: none)."""
    import pyuff
    data = np.asarray(data, dtype=np.float64)
    return pyuff.prepare_58(binary=binary, id1=id1, id2="ldvkit test", id3="NONE", id4="NONE", id5="NONE",
                            func_type=func_type, ver_num=0, load_case_id=0, rsp_ent_name=rsp_ent_name,
                            rsp_node=node, rsp_dir=direction, ref_ent_name="NONE", ref_node=ref_node, ref_dir=ref_dir,
                            ord_data_type=4, num_pts=data.size, abscissa_spacing=1, abscissa_min=t0,
                            abscissa_inc=dt, z_axis_value=0.0, abscissa_spec_data_type=17,
                            abscissa_axis_units_lab="s", ordinate_spec_data_type=spec,
                            ordinate_axis_units_lab=unit, ordinate_len_unit_exp=0, ordinate_force_unit_exp=0,
                            ordinate_temp_unit_exp=0, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
                            abscissa_temp_unit_exp=0, orddenom_spec_data_type=0, orddenom_len_unit_exp=0,
                            orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
                            z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
                            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", data=data,
                            x=t0 + np.arange(data.size) * dt)


def uff58(path, sets):
    """Write dataset dicts with pyuff's writer."""
    import pyuff
    if path.exists():
        path.unlink()
    pyuff.UFF(str(path)).write_sets(sets, mode="add")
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
