"""read_folder: manifest rules, per-channel files, records, ignored files, errors, metadata filling."""
import warnings

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.io import ShotReadError, read_folder, write_shot

EXPERIMENT = """[chain]
material = "chrome_steel"
heavy_diameter_mm = 19.05
light_diameter_mm = 15.978
n_beads = 34
[striker]
diameter_mm = 19.05
velocity_m_s = 0.94
[ldv]
angle_deg = 30
scale_m_s_per_V = 0.25
channel = "CH1"
[trigger]
channel = "CH2"
"""


def shot(particle=None, repetition=None, n=200, seed=0, **meta):
    rng = np.random.default_rng(seed)
    t = -2e-5 + np.arange(n) * 1e-6
    m = dict(particle=particle, repetition=repetition, ldv_channel="ldv", trigger_channel="trigger")
    m.update(meta)
    return Shot(t, {"ldv": rng.normal(size=n), "trigger": rng.normal(size=n)}, meta=m)


def tds_file(path, name, t, v):
    """A Tektronix TDS one-channel CSV like the TDS1012B writes."""
    head = [("Record Length", f"{len(t):e}"), ("Sample Interval", f"{t[1] - t[0]:e}"), ("Trigger Point", "0"),
            ("", ""), ("Source", name), ("Vertical Units", "V"), ("Horizontal Units", "s")]
    rows = []
    for i in range(len(t)):
        k, val = head[i] if i < len(head) else ("", "")
        rows.append(f"{k},{val},,{float(t[i])!r},{float(v[i])!r},")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(rows) + "\n")


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "experiment.toml").write_text(EXPERIMENT)
    return tmp_path


def test_native_folder_without_manifest(folder):
    write_shot(shot(1, 1, striker_velocity_m_s=0.95), folder / "p1" / "r1.csv.gz")
    write_shot(shot(2, 1, seed=1, angle_deg=30.0), folder / "p2" / "r1.csv")
    (folder / "truth.json").write_text("{}")
    (folder / "notes.txt").write_text("x")
    ss = read_folder(folder)
    assert len(ss) == 2 and ss.errors == []
    assert ss.ignored_files == ["notes.txt", "truth.json"]
    a, b = sorted(ss, key=lambda s: s.meta.particle)
    assert (a.meta.source, a.meta.striker_velocity_m_s, a.meta.angle_deg, a.meta.scale_m_s_per_V) == \
        ("p1/r1.csv.gz", 0.95, 30.0, 0.25)
    assert b.meta.striker_velocity_m_s is None          # unknown stays unknown, nominal not filled in
    assert (a.meta.ldv_channel, a.meta.trigger_channel) == ("ldv", "trigger")   # native: by column role
    np.testing.assert_array_equal(a.ldv, shot(1, 1).ldv)
    assert ss.experiment.ldv.channel == "CH1"


def test_native_header_value_wins_with_warning(folder):
    write_shot(shot(1, 1, angle_deg=45.0), folder / "a.csv")
    with pytest.warns(UserWarning, match="angle_deg 45.0 in the file, 30"):
        ss = read_folder(folder)
    assert ss[0].meta.angle_deg == 45.0


def test_missing_experiment_toml(tmp_path):
    with pytest.raises(FileNotFoundError, match="experiment.toml"):
        read_folder(tmp_path)


def test_manifest_joined_records_windows_and_errors(folder):
    t = -1e-5 + np.arange(50) * 2e-7
    tds_file(folder / "scope" / "F0000CH1.CSV", "CH1", t, np.sin(t * 1e5))
    tds_file(folder / "scope" / "F0000CH2.CSV", "CH2", t, np.cos(t * 1e5))
    # two per-channel files whose channels are both called CH1: order decides the roles
    tds_file(folder / "scope" / "F0001CH1.CSV", "CH1", t, 2 * np.sin(t * 1e5))
    tds_file(folder / "scope" / "G0001CH1.CSV", "CH1", t, 3 * np.cos(t * 1e5))
    lec = ["LECROYWR6100A,13017,Waveform", "Segments,2,SegmentSize,3", "Segment,TrigTime,TimeSinceSegment1",
           "#1,01-Jan-2020 10:00:00,0", "#2,01-Jan-2020 10:00:01,1.0", "Time,Ampl",
           "0,1", "1e-6,2", "2e-6,3", "0,4", "1e-6,5", "2e-6,6"]
    (folder / "lecroy.csv").write_text("\n".join(lec) + "\n")
    write_shot(Shot(np.arange(3) * 1e-6, {"CH1": [1.0, 2, 3], "CH2": [0.0, 1, 0]}), folder / "mso.csv",
               format="tektronix")
    (folder / "broken.csv").write_text("x-axis,1,2\nsecond,Volt,Volt\n0,1,2\n1e-9,1,zz\n")
    (folder / "extra.dat").write_text("not listed")
    manifest = ("\ufefffile,particle,repetition,striker_velocity_m_s\r\n"
                "scope\\F0000CH1.CSV+scope\\F0000CH2.CSV,1,1,0.93\r\n"
                "scope/F0001CH1.CSV+scope/G0001CH1.CSV,1,2,\r\n"
                "mso.csv,2,1,0.95\r\n"
                "lecroy.csv#2,3,1,\r\n"
                "broken.csv,4,1,\r\n"
                "nothere.csv,5,1,\r\n")
    (folder / "shots.csv").write_bytes(manifest.encode("utf-8"))
    ss = read_folder(folder)
    assert ss.ignored_files == ["extra.dat"]           # lecroy.csv record 1 not listed, but the file is read
    got = {(s.meta.particle, s.meta.repetition): s for s in ss}
    assert sorted(got) == [(1, 1), (1, 2), (2, 1)]
    s = got[(1, 1)]
    assert s.meta.source == "scope/F0000CH1.CSV+scope/F0000CH2.CSV"
    np.testing.assert_allclose(s.ldv, np.sin(t * 1e5), rtol=1e-15)
    np.testing.assert_allclose(s.trigger, np.cos(t * 1e5), rtol=1e-15)
    assert s.meta.striker_velocity_m_s == 0.93 and s.meta.angle_deg == 30.0
    s = got[(1, 2)]
    assert (s.meta.ldv_channel, s.meta.trigger_channel) == ("CH1", "CH1_2")
    np.testing.assert_allclose(s.trigger, 3 * np.cos(t * 1e5), rtol=1e-15)
    assert s.meta.striker_velocity_m_s is None
    assert got[(2, 1)].meta.ldv_channel == "CH1"
    errs = dict(ss.errors)
    assert set(errs) == {"lecroy.csv#2", "broken.csv", "nothere.csv"}
    assert "'Ampl'" in errs["lecroy.csv#2"] or "LDV channel 'CH1'" in errs["lecroy.csv#2"]
    assert "line 4, column 3" in errs["broken.csv"] and "'zz'" in errs["broken.csv"]
    assert "no such file" in errs["nothere.csv"]


def test_records_and_multi_record_without_k(folder):
    lec = ["LECROYWR6100A,13017,Waveform", "Segments,2,SegmentSize,2", "Segment,TrigTime,TimeSinceSegment1",
           "#1,a,0", "#2,b,1", "Time,CH1,CH2", "0,1,0", "1e-6,2,0", "0,4,0", "1e-6,5,0"]
    (folder / "lec.csv").write_text("\n".join(lec) + "\n")
    (folder / "shots.csv").write_text("file,particle,repetition\nlec.csv#1,1,1\nlec.csv#2,1,2\n")
    (folder / "experiment.toml").write_text(EXPERIMENT)
    ss = read_folder(folder)
    assert ss.errors == []
    np.testing.assert_array_equal(ss.select(repetition=2)[0].ldv, [4.0, 5.0])
    assert ss.select(repetition=2)[0].meta.source == "lec.csv#2"
    (folder / "shots.csv").write_text("file,particle,repetition\nlec.csv,1,1\n")
    ss = read_folder(folder)
    assert len(ss) == 0 and "holds 2 records" in ss.errors[0][1] and "lec.csv#1" in ss.errors[0][1]


@pytest.mark.parametrize("manifest, line, match", [
    ("file,particle\na.csv,1\n", 1, r"missing column\(s\) \['repetition'\]"),
    ("file,particle,repetition\na.csv,one,1\n", 2, "particle 'one', expected a positive integer"),
    ("file,particle,repetition\na.csv,1.5,1\n", 2, "particle '1.5', expected a positive integer"),
    ("file,particle,repetition\na.csv,1,1\nb.csv,1,1\n", 3, "already given on line 2"),
    ("file,particle,repetition\na.csv,1,1\na.csv,2,1\n", 3, "already listed on line 2"),
    ("file,particle,repetition,striker_velocity_m_s\na.csv,1,1,fast\n", 2, "striker_velocity_m_s 'fast'"),
    ("file,particle,repetition\n../a.csv,1,1\n", 2, "relative path inside"),
    ("file,particle,repetition\na.csv#0,1,1\n", 2, "record number"),
])
def test_manifest_errors_name_line(folder, manifest, line, match):
    write_shot(shot(1, 1), folder / "a.csv")
    (folder / "shots.csv").write_text(manifest)
    with pytest.raises(ShotReadError, match=match) as e:
        read_folder(folder)
    assert e.value.line == line and e.value.path.endswith("shots.csv")


def test_manifest_wins_over_native_header(folder):
    write_shot(shot(1, 1, striker_velocity_m_s=0.9), folder / "a.csv")
    (folder / "shots.csv").write_text("file,particle,repetition,striker_velocity_m_s\na.csv,7,3,0.96\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ss = read_folder(folder)
    assert (ss[0].meta.particle, ss[0].meta.repetition, ss[0].meta.striker_velocity_m_s) == (7, 3, 0.96)
    assert any("manifest says particle 7" in str(x.message) for x in w)


def test_non_native_csv_without_manifest_is_ignored_with_its_reason(folder):
    # issue 17: an instrument CSV without a manifest is not a shot of this folder, not a rejected one
    (folder / "k.csv").write_text("x-axis,1,2\nsecond,Volt,Volt\n0,1,2\n1e-9,1,2\n")
    ss = read_folder(folder)
    assert len(ss) == 0 and ss.errors == [] and ss.ignored_files == ["k.csv"]
    assert "not a native" in ss.ignored_reasons["k.csv"] and "keysight" in ss.ignored_reasons["k.csv"]


def test_progress_bar(folder, capsys):
    write_shot(shot(1, 1), folder / "a.csv")
    read_folder(folder, progress=True)
    assert "shot" in capsys.readouterr().err
