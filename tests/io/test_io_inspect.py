"""``ldvkit inspect``: text and JSON Lines output, exit codes."""
import json

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.cli import main
from ldvkit.io import write_shot

KEYS = {"file", "format", "n_samples", "sample_interval_s", "t0_s", "channels", "units", "saturated"}


def make(tmp_path):
    t = -1e-4 + np.arange(100) * 1e-6
    s = Shot(t, {"ldv": np.sin(t * 1e4), "trigger": np.cos(t * 1e4)}, meta=dict(
        particle=1, repetition=1, ldv_channel="ldv", trigger_channel="trigger"))
    s.channels["ldv"][4] = np.inf
    a = write_shot(s, tmp_path / "a.csv.gz")[0]
    k = write_shot(s, tmp_path / "k.csv", format="keysight")[0]
    return a, k


def test_json_lines(tmp_path, capsys):
    a, k = make(tmp_path)
    lec = tmp_path / "lec.csv"
    lec.write_text("LECROYWR,1,Waveform\nSegments,2,SegmentSize,2\nSegment,TrigTime,TimeSinceSegment1\n"
                   "#1,a,0\n#2,b,1\nTime,Ampl\n0,1\n1e-6,2\n0,3\n1e-6,4\n")
    assert main(["inspect", "--json", str(a), str(k), str(lec)]) == 0
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(rows) == 4 and all(KEYS <= set(r) for r in rows)
    assert rows[0]["format"] == "native" and rows[0]["n_samples"] == 100
    assert rows[0]["channels"] == ["ldv", "trigger"] and rows[0]["units"] == ["V", "V"]
    assert rows[0]["sample_interval_s"] == pytest.approx(1e-6) and rows[0]["t0_s"] == pytest.approx(-1e-4)
    assert rows[0]["saturated"] is True
    assert rows[1]["format"] == "keysight" and rows[1]["channels"] == ["1", "2"]
    assert [r["file"] for r in rows[2:]] == [f"{lec}#1", f"{lec}#2"] and [r["record"] for r in rows[2:]] == [1, 2]


def test_errors_give_exit_1(tmp_path, capsys):
    a, _ = make(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("x-axis,1\nsecond,Volt\n0,1\n1e-9,oops\n")
    assert main(["inspect", "--json", str(a), str(bad), str(tmp_path / "none.csv")]) == 1
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert set(rows[1]) == {"file", "error"} and "line 4, column 2" in rows[1]["error"]
    assert "no such file" in rows[2]["error"]


def test_text_output_and_out_file(tmp_path, capsys):
    a, k = make(tmp_path)
    assert main(["inspect", str(k)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"{k}: keysight, 100 samples, interval 1e-06 s") and "1 [V], 2 [V]" in line
    out = tmp_path / "o.jsonl"
    assert main(["inspect", "--json", "-o", str(out), str(a)]) == 0
    assert json.loads(out.read_text())["file"] == str(a)


# ------------------------------------------------------------------------------------ a folder (issue 19)
def _folder(tmp_path):
    """A shot folder: experiment.toml, shots.csv naming a native shot, a Keysight .bin and a TDS pair; a native
    file the manifest does not list, a file no reader knows, a hidden file."""
    t = -1e-4 + np.arange(100) * 1e-6
    s = Shot(t, {"ldv": np.sin(t * 1e4), "trigger": np.cos(t * 1e4)}, meta=dict(
        particle=1, repetition=1, ldv_channel="ldv", trigger_channel="trigger"))
    d = tmp_path / "run"
    (d / "sub").mkdir(parents=True)
    write_shot(s, d / "sub" / "a.csv")
    write_shot(s, d / "b.bin", format="keysight-bin")
    pair = write_shot(s, d / "F0000.CSV", format="tektronix-tds")
    write_shot(s, d / "extra.csv")
    (d / "notes.txt").write_text("bead 3 was loose\n")
    (d / ".hidden").write_text("x")
    (d / "experiment.toml").write_text("[chain]\n")
    (d / "shots.csv").write_text("file,particle,repetition\nsub/a.csv,1,1\nb.bin,1,2\n"
                                 f"{pair[0].name}+{pair[1].name},2,1\n")
    return d


def test_inspect_folder_lists_every_file(tmp_path, capsys):
    d = _folder(tmp_path)
    assert main(["inspect", "--json", str(d)]) == 1                # notes.txt: no reader knows it
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    by = {r["file"]: r for r in rows}
    assert list(by) == ["F0000CH1.CSV+F0000CH2.CSV", "b.bin", "experiment.toml", "extra.csv", "notes.txt",
                        "shots.csv", "sub/a.csv"]
    assert by["experiment.toml"] == {"file": "experiment.toml", "role": "experiment"}
    assert by["shots.csv"] == {"file": "shots.csv", "role": "manifest"}
    pair = by["F0000CH1.CSV+F0000CH2.CSV"]
    assert pair["format"] == "tektronix-tds" and pair["channels"] == ["CH1", "CH2"] and pair["listed"] is True
    assert by["b.bin"]["format"] == "keysight-bin" and by["b.bin"]["channels"] == ["1", "2"]
    assert by["b.bin"]["n_samples"] == 100 and by["b.bin"]["sample_interval_s"] == pytest.approx(1e-6)
    assert by["sub/a.csv"]["format"] == "native" and by["sub/a.csv"]["listed"] is True
    assert by["extra.csv"]["listed"] is False
    assert "error" in by["notes.txt"] and str(tmp_path) not in by["notes.txt"]["error"]


def test_inspect_folder_text_and_two_folders(tmp_path, capsys):
    d = _folder(tmp_path)
    (d / "notes.txt").unlink()
    assert main(["inspect", str(d)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("F0000CH1.CSV+F0000CH2.CSV: tektronix-tds, 100 samples")
    assert "experiment.toml: experiment setup" in text and "shots.csv: shot manifest" in text
    assert any(ln.startswith("extra.csv: native") and "not in shots.csv" in ln for ln in text)
    e = tmp_path / "other"
    e.mkdir()
    write_shot(Shot(np.arange(10) * 1e-6, {"x": np.zeros(10)}), e / "z.csv", format="keysight")
    assert main(["inspect", "--json", str(d), str(e)]) == 0
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert rows[-1]["file"] == f"{e.as_posix()}/z.csv" and "listed" not in rows[-1]
    assert rows[0]["file"] == f"{d.as_posix()}/F0000CH1.CSV+{d.as_posix()}/F0000CH2.CSV"
