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
