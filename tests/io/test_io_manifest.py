"""shots.csv as spreadsheets write it (issue 17): separators, BOMs, 1.0, notes, exclude; folder rules without a
manifest (non-shot CSVs ignored with a reason, identical copies read once); experiment.toml `channel = 1`."""
import pickle

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.experiment import parse_experiment
from ldvkit.io import ShotReadError, read_folder, write_shot
from ldvkit.io.folder import collapse_copies, read_manifest
from ldvkit.records import ShotRecord

EXPERIMENT = """[chain]
material = "chrome_steel"
heavy_diameter_mm = 19.05
light_diameter_mm = 15.978
n_beads = 34
[striker]
diameter_mm = 19.05
[ldv]
channel = "1"
[trigger]
channel = "2"
"""


def shot(particle=None, repetition=None, n=50, seed=0):
    rng = np.random.default_rng(seed)
    t = -1e-5 + np.arange(n) * 1e-6
    return Shot(t, {"ldv": rng.normal(size=n), "trigger": rng.normal(size=n)},
                meta=dict(particle=particle, repetition=repetition, ldv_channel="ldv", trigger_channel="trigger"))


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "experiment.toml").write_text(EXPERIMENT)
    for i, (p, r) in enumerate([(1, 1), (1, 2), (2, 1)]):
        write_shot(shot(p, r, seed=i), tmp_path / f"p{p}_r{r}.csv")
    return tmp_path


def test_semicolons_bom_decimal_comma(folder):
    (folder / "shots.csv").write_bytes("\ufeffFile;Particle;repetition;Striker_Velocity_m_s\r\n"
                                       "p1_r1.csv;1;1;0,94\r\np1_r2.csv;1;2;0.95\r\n".encode("utf-8"))
    rows = read_manifest(folder / "shots.csv")
    assert [(r.file, r.particle, r.repetition, r.striker_velocity_m_s) for r in rows] == \
        [("p1_r1.csv", 1, 1, 0.94), ("p1_r2.csv", 1, 2, 0.95)]
    ss = read_folder(folder)
    assert len(ss) == 2 and ss.errors == [] and ss.ignored_files == ["p2_r1.csv"]


def test_utf16_tab_separated(folder):
    # a spreadsheet's "Unicode text": UTF-16 with a BOM, tab separated
    (folder / "shots.csv").write_bytes("file\tparticle\trepetition\np1_r1.csv\t1\t1\n".encode("utf-16"))
    assert [(r.file, r.particle) for r in read_manifest(folder / "shots.csv")] == [("p1_r1.csv", 1)]


def test_integer_valued_floats_and_half_numbers(folder):
    (folder / "shots.csv").write_text("file,particle,repetition\np1_r1.csv,1.0,1\np1_r2.csv,1,2.00\n")
    assert [(r.particle, r.repetition) for r in read_manifest(folder / "shots.csv")] == [(1, 1), (1, 2)]
    (folder / "shots.csv").write_text("file,particle,repetition\np1_r1.csv,1,1\np1_r2.csv,1.5,2\n")
    with pytest.raises(ShotReadError) as e:
        read_manifest(folder / "shots.csv")
    assert (e.value.line, e.value.column) == (3, 2)
    assert "shots.csv" in str(e.value) and "particle '1.5'" in str(e.value) and "column 2" in str(e.value)


def test_notes_reach_the_shot_and_its_record(folder):
    (folder / "shots.csv").write_text("file,particle,repetition,notes\np1_r1.csv,1,1,<b>beam moved</b>\n"
                                      "p1_r2.csv,1,2,\nmissing.csv,2,1,battery low\n")
    ss = read_folder(folder)
    assert [s.meta.notes for s in ss] == ["<b>beam moved</b>", None]
    assert ss.errors[0].notes == "battery low"
    assert pickle.loads(pickle.dumps(ss.errors[0])).notes == "battery low"
    assert ShotRecord("a.csv", 1, 1, notes="beam moved").to_json()["notes"] == "beam moved"
    assert "notes" not in ShotRecord("a.csv", 1, 1).to_json()


@pytest.mark.parametrize("cell,excluded", [("TRUE", True), ("yes", True), ("1", True), ("Yes", True),
                                           ("false", False), ("0", False), ("No", False), ("", False)])
def test_exclude_column(folder, cell, excluded):
    (folder / "shots.csv").write_text(f"file,particle,repetition,exclude,notes\np1_r1.csv,1,1,{cell},bumped\n"
                                      "p1_r2.csv,1,2,,\n")
    ss = read_folder(folder)
    assert len(ss) == (1 if excluded else 2) and ss.errors == []
    assert ss.excluded == ([("p1_r1.csv", 1, 1, "bumped")] if excluded else [])
    assert "p1_r1.csv" not in ss.ignored_files           # listed as excluded, not as ignored


def test_excluded_file_is_never_read(folder):
    (folder / "broken.csv").write_text("# ldvkit_shot: 1\nzz\n")
    (folder / "shots.csv").write_text("file,particle,repetition,exclude\nbroken.csv,3,1,true\nnothere.csv,3,2,yes\n"
                                      "p1_r1.csv,1,1,no\n")
    ss = read_folder(folder)
    assert len(ss) == 1 and ss.errors == [] and [x.file for x in ss.excluded] == ["broken.csv", "nothere.csv"]


def test_bad_exclude_value_names_line_and_column(folder):
    (folder / "shots.csv").write_text("file,particle,repetition,exclude\np1_r1.csv,1,1,maybe\n")
    with pytest.raises(ShotReadError) as e:
        read_manifest(folder / "shots.csv")
    assert (e.value.line, e.value.column) == (2, 4) and "maybe" in str(e.value)


def test_channel_as_an_integer():
    e = parse_experiment(EXPERIMENT.replace('channel = "1"', "channel = 1").replace('channel = "2"', "channel = 2"))
    assert (e.ldv.channel, e.trigger.channel) == ("1", "2")
    with pytest.raises(ValueError, match="ldv.channel"):
        parse_experiment(EXPERIMENT.replace('channel = "1"', "channel = 1.5"))


def test_non_shot_csv_without_manifest_is_ignored_with_reason(folder):
    (folder / "calibration.csv").write_text("frequency_Hz,gain_dB\n100,0.1\n200,0.2\n")
    (folder / "scope.csv").write_text("x-axis,1,2\nsecond,Volt,Volt\n0,1,2\n1e-6,1,2\n")
    (folder / "bad_native.csv").write_text("# ldvkit_shot: 1\n# particle: 3\ntime_s,ldv_V,trigger_V\n0,1,zz\n")
    ss = read_folder(folder)
    assert len(ss) == 3
    assert [e.file for e in ss.errors] == ["bad_native.csv"]          # a broken shot is still an error
    assert ss.ignored_files == ["calibration.csv", "scope.csv"]
    assert ss.ignored_reasons["calibration.csv"].startswith("not a shot file")
    assert "keysight" in ss.ignored_reasons["scope.csv"] and "ldvkit init" in ss.ignored_reasons["scope.csv"]


def test_identical_copies_are_read_once_keeping_the_original(folder):
    (folder / "backup").mkdir()
    data = (folder / "p1_r1.csv").read_bytes()
    (folder / "backup" / "p1_r1.csv").write_bytes(data)
    (folder / "p1_r1 - Copy.csv").write_bytes(data)
    (folder / "a.csv").write_bytes((folder / "p1_r2.csv").read_bytes())     # no copy words: the shorter is kept
    (folder / "notes.txt").write_text("x")
    ss = read_folder(folder)
    assert sorted(s.meta.source for s in ss) == ["a.csv", "p1_r1.csv", "p2_r1.csv"]
    assert ss.duplicate_files == [("p1_r1.csv", "backup/p1_r1.csv"), ("p1_r1.csv", "p1_r1 - Copy.csv"),
                             ("a.csv", "p1_r2.csv")]
    assert ss.errors == [] and ss.ignored_files == ["notes.txt"] and ss.duplicates() == {}
    # deterministic and order-free
    kept, dups = collapse_copies(folder, ["p1_r1 - Copy.csv", "backup/p1_r1.csv", "p1_r1.csv"])
    assert kept == ["p1_r1.csv"] and dups == [("p1_r1.csv", "backup/p1_r1.csv"), ("p1_r1.csv", "p1_r1 - Copy.csv")]
    # carried by _with, copy and pickling
    for other in (ss.select(particle=1), ss[:1], ss.copy(), pickle.loads(pickle.dumps(ss))):
        assert other.duplicate_files == ss.duplicate_files and other.ignored_reasons == ss.ignored_reasons


def test_manifest_rows_with_identical_files(folder):
    (folder / "again.csv").write_bytes((folder / "p1_r1.csv").read_bytes())
    (folder / "shots.csv").write_text("file,particle,repetition\np1_r1.csv,1,1\nagain.csv,1,3\np2_r1.csv,2,1\n")
    ss = read_folder(folder)
    assert sorted((s.meta.particle, s.meta.repetition) for s in ss) == [(1, 1), (2, 1)]
    assert ss.duplicate_files == [("p1_r1.csv", "again.csv")]
    assert ss.ignored_files == ["p1_r2.csv"] and ss.ignored_reasons == {"p1_r2.csv": "not listed in shots.csv"}


def test_unlisted_copy_of_a_listed_file_says_so(folder):
    (folder / "backup").mkdir()
    (folder / "backup" / "p1_r1.csv").write_bytes((folder / "p1_r1.csv").read_bytes())
    (folder / "shots.csv").write_text("file,particle,repetition\np1_r1.csv,1,1\n")
    ss = read_folder(folder)
    assert ss.ignored_reasons == {"backup/p1_r1.csv": "byte-identical copy of p1_r1.csv (not listed in shots.csv)",
                                  "p1_r2.csv": "not listed in shots.csv", "p2_r1.csv": "not listed in shots.csv"}


def test_records_of_one_file_are_not_copies_but_a_copied_file_is(folder):
    lec = ["LECROYWR6100A,13017,Waveform", "Segments,2,SegmentSize,3", "Segment,TrigTime,TimeSinceSegment1",
           "#1,01-Jan-2020 10:00:00,0", "#2,01-Jan-2020 10:00:01,1.0", "Time,Ampl",
           "0,1", "1e-6,2", "2e-6,3", "0,4", "1e-6,5", "2e-6,6"]
    (folder / "seq.csv").write_text("\n".join(lec) + "\n")
    (folder / "seq - Copy.csv").write_text("\n".join(lec) + "\n")
    (folder / "shots.csv").write_text("file,particle,repetition\nseq.csv#1,5,1\nseq.csv#2,5,2\n"
                                      "seq - Copy.csv#2,5,3\nseq - Copy.csv#1,6,1\n")
    ss = read_folder(folder)
    assert ss.duplicate_files == [("seq.csv#2", "seq - Copy.csv#2"), ("seq.csv#1", "seq - Copy.csv#1")]
    assert sorted(e.file for e in ss.errors) == ["seq.csv#1", "seq.csv#2"]   # no 'CH1' channel: read, not copies
    assert "seq - Copy.csv" not in ss.ignored_files


def test_copies_reach_the_duplicate_content_check(folder):
    from ldvkit.report import checks
    (folder / "backup").mkdir()
    (folder / "backup" / "p1_r1.csv").write_bytes((folder / "p1_r1.csv").read_bytes())
    found = checks._duplicates(read_folder(folder))
    assert [c.code for c in found] == ["duplicate_content"] and "backup/p1_r1.csv" in found[0].message
