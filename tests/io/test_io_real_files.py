"""Real files that were refused or split wrongly (issue 21, section 3), rebuilt here with known numbers: a UFF58
file whose closing ``-1`` line is padded with blanks (HBM catman writes every line to 80 columns), UFF58 datasets
that share a response node without being one acquisition (a multi-point set re-measuring node 1), the
reference/response pairing that does group datasets, and the Rigol DS1000D CSV ``X,CH 1 (V),CH 2 (V)``.
"""
import numpy as np
import pytest

import _binfiles as B
from ldvkit.commands.inspect import inspect_file
from ldvkit.io import detect_format, read_records, read_shot

# ------------------------------------------------------------------------------------ UFF58: padded closing line
_CATMAN_VALUES = [-3.81956, -3.56616, -2.98987, -2.62207, -3.22879, -3.63712, -3.90210, -3.69214, -3.42426, -3.48508,
                  -4.03966, -3.46046, -5.84096]


def _catman_like(path, pad):
    """One ascii dataset 58, 13 single-precision values at 5e-5 s, 6 per line (the last line holds one), every line
    padded to 80 columns (`pad`) or not."""
    lines = ["    -1", "    58", "acc : m/s^2", "UFF58 written like a catman export", "18-Dec-26 05:00:00", "NONE",
             "NONE", "    1         0    0         0 NONE               0   0 NONE               0   0",
             "         2        13         1 0.00000E+000 5.00000E-005 0.00000E+000",
             "        17    0    0    0 Time                 s",
             "        12    0    0    0 acc                  m/s^2",
             "         0    0    0    0 NONE                 NONE",
             "         0    0    0    0 NONE                 NONE"]
    for i in range(0, len(_CATMAN_VALUES), 6):
        lines.append("".join(f"{v:13.5E}" for v in _CATMAN_VALUES[i:i + 6]))
    lines.append("    -1")
    path.write_text("".join((ln.ljust(80) if pad else ln) + "\n" for ln in lines))
    return path


@pytest.mark.parametrize("pad", [True, False], ids=["padded-80", "unpadded"])
def test_uff_closing_line_with_trailing_blanks(tmp_path, pad):
    p = _catman_like(tmp_path / "catman.uff", pad)
    if pad:
        assert p.read_bytes().endswith(b"    -1" + b" " * 74 + b"\n")
    s = read_shot(p)
    assert s.meta.format == "uff58" and list(s.channels) == ["acc : m/s^2"] and s.units == {"acc : m/s^2": "m/s^2"}
    np.testing.assert_allclose(s.channels["acc : m/s^2"], _CATMAN_VALUES, rtol=1e-6)
    np.testing.assert_allclose(s.time, np.arange(13) * 5e-5, rtol=0, atol=1e-15)


def test_uff_padded_file_cut_inside_a_dataset_still_refused(tmp_path):
    raw = _catman_like(tmp_path / "catman.uff", True).read_bytes()
    (tmp_path / "cut.uff").write_bytes(raw[:-81 - 40])          # the -1 line and half the last data line gone
    with pytest.raises(Exception, match="truncated|cut"):
        read_records(tmp_path / "cut.uff")


# ------------------------------------------------------------------------------------ UFF58: records
def _sig(k, n=120):
    return np.sin(np.arange(n) * 0.05 * (k + 1)) + 0.01 * k


def test_uff_datasets_at_one_node_are_separate_records(tmp_path):
    """Like pyuff's MPSTD#Set001 file: 4 time datasets 'MPS set1 Dof1'..'Dof4' at response nodes 1, 2, 3, 1 (all
    direction 3, one abscissa, no reference DOF): four records, never Dof1 and Dof4 as two channels of one."""
    sets = [B.uff58_set(_sig(k), dt=1e-4, node=node, direction=3, id1=f"MPS set1 Dof{k + 1}", unit="m/s^2", spec=12,
                        binary=1) for k, node in enumerate((1, 2, 3, 1))]
    recs = read_records(B.uff58(tmp_path / "mps.uff", sets))
    assert len(recs) == 4
    assert [list(r.channels) for r in recs] == [[f"MPS set1 Dof{k}"] for k in (1, 2, 3, 4)]
    assert [r.meta.header["point"] for r in recs] == [1, 2, 3, 1]
    assert [r.meta.header["datasets"] for r in recs] == [[1], [2], [3], [4]]
    assert [r.meta.source.rsplit("#", 1)[1] for r in recs] == ["1", "2", "3", "4"]
    for k, r in enumerate(recs):
        np.testing.assert_array_equal(r.channels[f"MPS set1 Dof{k + 1}"], _sig(k))


def test_uff_reference_response_pairing_groups_one_acquisition(tmp_path):
    """One reference (node 100 +z, its own reference) and three responses naming it, written reference first, one
    abscissa: one record, every channel its own name (two responses share node 5 and id1 'Vib')."""
    sets = [B.uff58_set(_sig(0), dt=1e-6, node=100, direction=3, id1="Force", unit="N", spec=13, ref_node=100,
                        ref_dir=3, binary=1)]
    for k, node in enumerate((4, 5, 5), start=1):
        sets.append(B.uff58_set(_sig(k), dt=1e-6, node=node, id1="Vib", ref_node=100, ref_dir=3, binary=1))
    sets.append(B.uff58_set(_sig(9), dt=2e-6, node=6, id1="Vib", ref_node=100, ref_dir=3))   # another time axis
    recs = read_records(B.uff58(tmp_path / "frf_time.uff", sets))
    assert len(recs) == 2
    assert list(recs[0].channels) == ["Force", "Vib", "Vib_2", "Vib_3"]
    assert recs[0].units == {"Force": "N", "Vib": "m/s", "Vib_2": "m/s", "Vib_3": "m/s"}
    assert recs[0].meta.header["datasets"] == [1, 2, 3, 4] and recs[0].meta.header["point"] == 4
    for name, k in (("Force", 0), ("Vib", 1), ("Vib_2", 2), ("Vib_3", 3)):
        np.testing.assert_array_equal(recs[0].channels[name], _sig(k))
    assert list(recs[1].channels) == ["Vib"] and recs[1].sample_interval == pytest.approx(2e-6, rel=1e-12)


@pytest.mark.parametrize("ref_first", [True, False], ids=["reference-first", "reference-last"])
def test_uff_scan_reference_copy_pairs_with_its_point(tmp_path, ref_first):
    """A scan that re-records its reference at every point pairs each response with its own point's copy, whichever
    side the file writes it on."""
    sets = []
    for k, node in enumerate((7, 8, 9)):
        vib = B.uff58_set(_sig(k), dt=1e-6, node=node, id1="Vib", ref_node=1000, ref_dir=1, binary=1)
        ref = B.uff58_set(-_sig(k), dt=1e-6, node=1000, direction=1, id1="Ref1", unit="V", spec=0, binary=1)
        sets += [ref, vib] if ref_first else [vib, ref]
    recs = read_records(B.uff58(tmp_path / "scan.uff", sets))
    assert [r.meta.header["point"] for r in recs] == [7, 8, 9]
    for k, r in enumerate(recs):
        assert sorted(r.channels) == ["Ref1", "Vib"]
        np.testing.assert_array_equal(r.channels["Ref1"], -r.channels["Vib"])
        np.testing.assert_array_equal(r.channels["Vib"], _sig(k))


# ------------------------------------------------------------------------------------ Rigol DS1000D CSV
def _ds1102d(path, n=1024):
    """Like RigolWFM's DS1102D-A.csv: 'X,CH 1 (V),CH 2 (V)', no second header line, time in s (8 decimals)."""
    t = -0.004688 + np.arange(n) * 1.001e-5
    a = np.round(4.0 + 4.0 * np.sin(np.arange(n) * 0.02), 2)
    b = np.round(8.4 - 0.04 * (np.arange(n) % 7), 2)
    rows = [f"{ti:.8f},{x:.2f},{y:.2f}" for ti, x, y in zip(t, a, b)]
    path.write_text("X,CH 1 (V),CH 2 (V)\n" + "\n".join(rows) + "\n")
    return path, t, a, b


def test_rigol_ds1000d_csv_unit_in_column_name(tmp_path):
    p, t, a, b = _ds1102d(tmp_path / "DS1102D-A.csv")
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert s.meta.format == "rigol" and list(s.channels) == ["CH1", "CH2"] and s.units == {"CH1": "V", "CH2": "V"}
    assert s.n_samples == 1024
    np.testing.assert_allclose(s.time, np.round(t, 8), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(s.channels["CH1"], a)
    np.testing.assert_array_equal(s.channels["CH2"], b)
    info, = inspect_file(str(p))
    assert info["format"] == "rigol" and info["channels"] == ["CH1", "CH2"] and info["units"] == ["V", "V"]


def test_rigol_ds1000d_csv_millivolt_unit(tmp_path):
    p = tmp_path / "mv.csv"
    p.write_text("X,CH 1 (mV),CH 2 (V)\n-1.0e-05,250,1.5\n0.0,500,1.0\n1.0e-05,750,0.5\n")
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2"] and s.units == {"CH1": "V", "CH2": "V"}
    np.testing.assert_allclose(s.channels["CH1"], [0.25, 0.5, 0.75])


def test_uff_unpaired_records_can_be_joined_in_the_manifest(tmp_path):
    """A file that writes the vibrometer and the reference channel of each point at one node without a reference
    DOF: two records per point (the file does not pair them), a note saying so, and shots.csv joining them
    (``scan.uff#1+scan.uff#2``) makes one shot of them."""
    from ldvkit import synth
    from ldvkit.io import read_folder
    run = synth.generate("AR2", repetitions=1, particles=[1, 2], n_beads=4, seed=2)
    folder = synth.write_folder(run, tmp_path / "d", format="uff58")
    sets, rows = [], ["file,particle,repetition,striker_velocity_m_s"]
    for k, shot in enumerate(run.shots):
        dt, t0 = shot.sample_interval, float(shot.time[0])
        sets.append(B.uff58_set(shot.ldv, dt=dt, t0=t0, node=k + 1, id1="Vib", unit="V", spec=0, binary=1))
        sets.append(B.uff58_set(shot.trigger, dt=dt, t0=t0, node=k + 1, id1="Ref1", unit="V", spec=0, binary=1))
        rows.append(f"scan.uff#{2 * k + 1}+scan.uff#{2 * k + 2},{shot.meta.particle},{shot.meta.repetition},"
                    f"{shot.meta.striker_velocity_m_s!r}")
    for p in folder.glob("p*.uff"):
        p.unlink()
    B.uff58(folder / "scan.uff", sets)
    (folder / "shots.csv").write_text("\n".join(rows) + "\n")
    recs = read_records(folder / "scan.uff")
    assert [list(r.channels) for r in recs] == [["Vib"], ["Ref1"], ["Vib"], ["Ref1"]]
    assert "join them in shots.csv as scan.uff#1+scan.uff#2" in recs[0].meta.header["notes"][0]
    back = read_folder(folder)
    assert back.errors == [] and len(back) == 2
    for orig, got in zip(run.shots, back):
        assert got.meta.source.startswith("scan.uff#") and list(got.channels) == ["Vib", "Ref1"]
        np.testing.assert_array_equal(got.ldv, orig.ldv)
        np.testing.assert_array_equal(got.trigger, orig.trigger)
    lazy = read_folder(folder, lazy=True)                     # the loader reads both records again
    np.testing.assert_array_equal(lazy.shots[1].ldv, run.shots[1].ldv)
