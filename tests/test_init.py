"""``ldvkit init`` (issue 17): shots.csv from the file names and an experiment.toml template, checked against
the manifest and setup ``ldvkit synth`` wrote (the truth), then read back by ``ldvkit report``."""
import csv
import json
import shutil

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.cli import main
from ldvkit.commands.init import compile_pattern, detect_pattern, plan_folder
from ldvkit.experiment import read_experiment
from ldvkit.io import read_folder, write_shot

FORMATS = ("native", "keysight", "tektronix", "picoscope")


@pytest.fixture(scope="module")
def synth_folders(tmp_path_factory):
    """One small synthetic folder per format (3 particles x 2 repetitions, short records)."""
    root = tmp_path_factory.mktemp("synth")
    out = {}
    for fmt in FORMATS:
        d = root / fmt
        assert main(["synth", "--case", "R1", "--repetitions", "2", "--particles", "1-3", "--post-trigger", "6e-4",
                     "--format", fmt, "--seed", "5", "-o", str(d), "-q"]) == 0
        out[fmt] = d
    return out


def _rows(path):
    with open(path, newline="") as f:
        return [(r["file"], int(r["particle"]), int(r["repetition"])) for r in csv.DictReader(f)]


def _bare(synth_folders, fmt, tmp_path):
    """A copy of the synth folder without its shots.csv and experiment.toml."""
    d = tmp_path / fmt
    shutil.copytree(synth_folders[fmt], d)
    truth_rows = _rows(d / "shots.csv")
    truth_exp = read_experiment(d / "experiment.toml")
    (d / "shots.csv").unlink()
    (d / "experiment.toml").unlink()
    return d, truth_rows, truth_exp


@pytest.mark.parametrize("fmt", FORMATS)
def test_init_finds_what_synth_wrote(synth_folders, fmt, tmp_path, capsys):
    d, truth_rows, truth_exp = _bare(synth_folders, fmt, tmp_path)
    assert main(["init", str(d)]) == 0
    assert "p{particle}_r{repetition}" in capsys.readouterr().out
    assert sorted(_rows(d / "shots.csv")) == sorted(truth_rows)
    exp = read_experiment(d / "experiment.toml")
    assert (exp.ldv.channel, exp.trigger.channel) == (truth_exp.ldv.channel, truth_exp.trigger.channel)
    assert exp.chain.diameters_mm == truth_exp.chain.diameters_mm
    assert (exp.ldv.angle_deg, exp.ldv.scale_m_s_per_V) == (truth_exp.ldv.angle_deg, truth_exp.ldv.scale_m_s_per_V)
    text = (d / "experiment.toml").read_text()
    assert "[V]" in text and ("GUESS" in text or fmt == "native")
    ss = read_folder(d)
    assert len(ss) == len(truth_rows) and ss.errors == [] and ss.ignored_files == ["truth.json"]


def _report(d, out):
    rc = main(["report", str(d), "-o", str(out), "-q", "--no-compare-sim", "--jobs", "1"])
    return rc, json.loads((out / "summary.json").read_text()) if rc == 0 else None


@pytest.mark.parametrize("fmt", ["keysight", pytest.param("native", marks=pytest.mark.slow),
                                 pytest.param("tektronix", marks=pytest.mark.slow)])
def test_init_then_report(synth_folders, fmt, tmp_path):
    d, truth_rows, _ = _bare(synth_folders, fmt, tmp_path)
    assert main(["init", str(d), "-q"]) == 0
    # a lab marks one shot excluded and writes notes (with markup that must arrive escaped)
    with open(d / "shots.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    rows[0]["notes"] = "<i>beam moved</i>"
    rows[-1]["exclude"] = "Yes"
    with open(d / "shots.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    rc, s = _report(d, tmp_path / "out")
    assert rc == 0
    assert s["n_shots"] == len(truth_rows) - 1 and s["n_ok"] == s["n_shots"]
    assert [x["file"] for x in s["excluded_shots"]] == [truth_rows[-1][0]]
    assert s["shots"][0]["notes"] == "<i>beam moved</i>"
    assert s["ignored_reasons"] == {"truth.json": "not listed in shots.csv"}
    page = (tmp_path / "out" / "report.html").read_text()
    assert "&lt;i&gt;beam moved&lt;/i&gt;" in page and "<i>beam moved" not in page
    assert "Excluded shots (1)" in page
    assert "not listed in shots.csv" in page                          # the ignored file's reason


def test_instrument_files_without_manifest_point_at_init(synth_folders, tmp_path, capsys):
    d = tmp_path / "k"
    shutil.copytree(synth_folders["keysight"], d)
    (d / "shots.csv").unlink()
    assert main(["report", str(d), "-o", str(tmp_path / "out"), "-q", "--no-compare-sim", "--jobs", "1"]) == 1
    err = capsys.readouterr().err
    assert "6 of them: a keysight file, not a native ldvkit shot" in err and "ldvkit init" in err


def test_never_overwrites(synth_folders, tmp_path, capsys):
    d, _, _ = _bare(synth_folders, "keysight", tmp_path)
    (d / "shots.csv").write_text("mine\n")
    assert main(["init", str(d)]) == 1
    err = capsys.readouterr().err
    assert "shots.csv" in err and "never overwrites" in err
    assert (d / "shots.csv").read_text() == "mine\n" and not (d / "experiment.toml").exists()
    (d / "shots.csv").unlink()
    (d / "experiment.toml").write_text("# mine\n")
    assert main(["init", str(d), "-q"]) == 1
    assert "experiment.toml" in capsys.readouterr().err and not (d / "shots.csv").exists()
    assert (d / "experiment.toml").read_text() == "# mine\n"
    assert main(["init", str(d), "--manifest-only", "-q"]) == 0              # keeps experiment.toml
    assert (d / "experiment.toml").read_text() == "# mine\n" and len(_rows(d / "shots.csv")) == 6
    assert not [p for p in d.iterdir() if p.name.startswith(".")]             # no temporary left


def _shot(n=40, seed=0):
    rng = np.random.default_rng(seed)
    t = -1e-5 + np.arange(n) * 1e-6
    return Shot(t, {"ldv": rng.normal(size=n), "trigger": rng.normal(size=n)},
                meta=dict(ldv_channel="ldv", trigger_channel="trigger"))


def test_zero_padded_reordered_placeholders(tmp_path):
    for k, (p, r) in enumerate([(7, 3), (12, 1), (7, 1)]):
        write_shot(_shot(seed=k), tmp_path / f"Run{r:03d}-bead{p:04d}.csv", format="keysight")
    plan = plan_folder(tmp_path, "run{repetition}-bead{particle}")           # matching ignores case
    assert plan["rows"] == [("Run001-bead0007.csv", 7, 1), ("Run003-bead0007.csv", 7, 3),
                            ("Run001-bead0012.csv", 12, 1)]
    # detected: "Run" marks the repetition, "bead" the particle, whatever their order
    assert detect_pattern(sorted(p.name for p in tmp_path.iterdir()))[0] == "Run{repetition}-bead{particle}"
    assert plan_folder(tmp_path)["rows"] == plan["rows"]


def test_pattern_errors():
    with pytest.raises(ValueError, match="unknown placeholder"):
        compile_pattern("p{bead}_r{repetition}")
    with pytest.raises(ValueError, match="no {particle}"):
        compile_pattern("r{repetition}")
    m = compile_pattern("p{particle}_r{repetition}").search("day 2/p003_r10")
    assert (int(m["particle"]), int(m["repetition"])) == (3, 10)
    with pytest.raises(ValueError, match="--pattern"):
        detect_pattern(["x1y2z3.csv", "x4y5z6.csv"])       # three unmarked numbers vary
    with pytest.raises(ValueError, match="running file number"):
        detect_pattern(["tek0000ALL.csv", "tek0001ALL.csv"])


def test_tektronix_tds_one_file_per_channel(tmp_path):
    """TDS saves, one folder per shot renamed p01_r1 ...: F0000CH1.CSV (LDV) + F0000CH2.CSV (trigger)."""
    k = 0
    for p in (1, 2):
        for r in (1, 2):
            s = _shot(seed=k)
            write_shot(s, tmp_path / f"p{p:02d}_r{r}" / f"F{k:04d}.CSV", format="tektronix-tds")
            (tmp_path / f"p{p:02d}_r{r}" / f"F{k:04d}TEK.SET").write_text("setup")
            k += 1
    plan = plan_folder(tmp_path)
    assert plan["pattern"] == "p{particle}_r{repetition}/F*CH{channel}" and plan["per_channel"] == ("1", "2")
    assert plan["rows"][0] == ("p01_r1/F0000CH1.CSV+p01_r1/F0000CH2.CSV", 1, 1)
    assert len(plan["rows"]) == 4
    assert main(["init", str(tmp_path), "-q"]) == 0
    ss = read_folder(tmp_path)
    assert len(ss) == 4 and ss.errors == []
    got = ss.select(particle=2, repetition=1)[0]
    want = _shot(seed=2)
    np.testing.assert_allclose(got.ldv, want.channels["ldv"], rtol=1e-12)
    np.testing.assert_allclose(got.trigger, want.channels["trigger"], rtol=1e-12)
    # the LDV on CH2: --channels puts its file first
    swapped = plan_folder(tmp_path, channels="2,1")
    assert swapped["rows"][0][0] == "p01_r1/F0000CH2.CSV+p01_r1/F0000CH1.CSV"
    assert "F0000TEK.SET" not in " ".join(r[0] for r in plan["rows"])


LECROY = ["LECROYWR6100A,13017,Waveform", "Segments,2,SegmentSize,3", "Segment,TrigTime,TimeSinceSegment1",
          "#1,01-Jan-2020 10:00:00,0", "#2,01-Jan-2020 10:00:01,1.0", "Time,Ampl",
          "0,1", "1e-6,2", "2e-6,3", "0,4", "1e-6,5", "2e-6,6"]


def test_multi_record_files_become_repetitions(tmp_path):
    for p in (3, 4):
        (tmp_path / f"bead{p:02d}.csv").write_text("\n".join(LECROY[:-1] + [f"2e-6,{p}"]) + "\n")
    plan = plan_folder(tmp_path)
    assert plan["pattern"] == "bead{particle}"
    assert plan["rows"] == [("bead03.csv#1", 3, 1), ("bead03.csv#2", 3, 2), ("bead04.csv#1", 4, 1),
                            ("bead04.csv#2", 4, 2)]
    with pytest.raises(ValueError, match="holds 2 records"):
        plan_folder(tmp_path, "bead{particle}{repetition}")


def test_unmatched_files_and_copies(tmp_path):
    for k, (p, r) in enumerate([(1, 1), (1, 2), (2, 1)]):
        write_shot(_shot(seed=k), tmp_path / f"p{p}_r{r}.csv", format="keysight")
    (tmp_path / "backup").mkdir()
    shutil.copy(tmp_path / "p1_r1.csv", tmp_path / "backup" / "p1_r1.csv")
    shutil.copy(tmp_path / "p1_r2.csv", tmp_path / "p1_r2 - Copy.csv")
    (tmp_path / "readme.md").write_text("notes")
    plan = plan_folder(tmp_path)
    assert [r[0] for r in plan["rows"]] == ["p1_r1.csv", "p1_r2.csv", "p2_r1.csv"]
    assert sorted(plan["copies"]) == [("p1_r1.csv", "backup/p1_r1.csv"), ("p1_r2.csv", "p1_r2 - Copy.csv")]
    write_shot(_shot(seed=9), tmp_path / "calibration.csv", format="keysight")
    with pytest.raises(ValueError, match="calibration.csv") as e:
        plan_folder(tmp_path)
    assert "--skip-unmatched" in str(e.value)
    assert [r[0] for r in plan_folder(tmp_path, skip_unmatched=True)["rows"]] == [r[0] for r in plan["rows"]]
    # a second, different file for one shot is refused, naming both
    write_shot(_shot(seed=8), tmp_path / "backup" / "p2_r1.csv", format="keysight")
    with pytest.raises(ValueError, match="p2_r1.csv and p2_r1.csv|backup/p2_r1.csv"):
        plan_folder(tmp_path, skip_unmatched=True)


def test_a_third_channel_is_left_out(tmp_path, capsys):
    for k, p in enumerate((1, 2)):
        s = _shot(seed=k)
        s.channels["aux"] = np.full(s.n_samples, float(k))
        s.units["aux"] = "V"
        write_shot(s, tmp_path / f"bead{p}_.CSV", format="tektronix-tds")    # bead1_CH1 .. bead1_CH3
    assert main(["init", str(tmp_path), "--pattern", "bead{particle}_CH{channel}"]) == 0
    assert "2 file(s) of other channels left out, e.g. bead1_CH3.CSV" in capsys.readouterr().out
    assert _rows(tmp_path / "shots.csv") == [("bead1_CH1.CSV+bead1_CH2.CSV", 1, 1),
                                             ("bead2_CH1.CSV+bead2_CH2.CSV", 2, 1)]
