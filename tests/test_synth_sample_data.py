"""The committed sample_data/ folders: readable, complete, consistent with their truth, reproducible."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ldvkit.io import read_folder

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_data"
CASES = {"AR1": 32, "R1": 34, "AR2": 38, "R2": 39}


def _need(folder: Path):
    if not (folder / "truth.json").is_file():
        pytest.skip(f"{folder} not generated (sh sample_data/make_sample_data.sh)")


def test_sample_data_is_small():
    files = [p for p in SAMPLES.rglob("*") if p.is_file()]
    if not files:
        pytest.skip("no sample_data")
    assert sum(p.stat().st_size for p in files) < 25e6


@pytest.mark.parametrize("case", list(CASES))
def test_sample_folder_reads_and_matches_truth(case):
    folder = SAMPLES / case
    _need(folder)
    ss = read_folder(folder)
    truth = json.loads((folder / "truth.json").read_text(encoding="utf-8"))
    n = CASES[case]
    assert ss.errors == [] and ss.ignored_files == ["truth.json"]
    assert ss.experiment.chain.n_beads == n and truth["case"] == case
    assert ss.particles == list(range(1, n + 1)) and ss.repetitions == [1, 2, 3, 4, 5]
    assert ss.missing() == {} and ss.duplicates() == {}
    assert len(truth["shots"]) == len(ss) == 5 * n
    assert np.asarray(truth["clean"]["velocity_m_s"]).shape == (n, len(truth["clean"]["t_s"]))
    by_file = {e["file"]: e for e in truth["shots"]}
    lsb = truth["adc_lsb_V"]
    for shot in ss:
        e = by_file[shot.meta.source]
        assert (shot.meta.particle, shot.meta.repetition) == (e["particle"], e["repetition"])
        assert shot.meta.striker_velocity_m_s == e["striker_velocity_m_s"]
        assert shot.n_samples == 2000 and shot.time[200] == 0.0 and not shot.saturated
        assert shot.trigger[200] >= 0.5 > shot.trigger[199]
        assert -30e-6 < e["impact_time_s"] < 0
        # values are ADC levels, written with enough digits to recover each code
        for a in (shot.ldv, shot.trigger):
            assert np.abs(a / lsb - np.rint(a / lsb)).max() < 0.15
    v0 = np.array([e["striker_velocity_m_s"] for e in truth["shots"]])
    assert abs(v0.mean() - 0.94) < 5 * 0.017 / np.sqrt(v0.size)


def test_sample_gzip_streams_are_deterministic():
    files = sorted(SAMPLES.glob("*/*.csv.gz"))
    if not files:
        pytest.skip("no sample_data")
    for p in files[::25]:
        head = p.read_bytes()[:10]
        assert head[:3] == b"\x1f\x8b\x08"
        assert head[3] & 0x08 == 0, f"{p}: gzip header holds a file name"
        assert head[4:8] == b"\0\0\0\0", f"{p}: gzip header holds an mtime"


@pytest.mark.slow
def test_sample_data_regenerates_bit_for_bit(tmp_path):
    """The README's commands, run again into a temporary folder, give identical bytes."""
    if not (SAMPLES / "make_sample_data.sh").is_file():
        pytest.skip("no sample_data/make_sample_data.sh")
    seeds = {"AR1": 1, "R1": 2, "AR2": 3, "R2": 4}
    script = (SAMPLES / "make_sample_data.sh").read_text()
    for case, seed in seeds.items():
        assert f"--case {case} " in script.replace("  ", " ") and f"--seed {seed} " in script
        _need(SAMPLES / case)
        out = tmp_path / case
        subprocess.run([sys.executable, "-m", "ldvkit", "synth", "--case", case, "--repetitions", "5",
                        "--seed", str(seed), "--gzip", "-q", "-o", str(out)], check=True, cwd=ROOT)
        want = {p.relative_to(SAMPLES / case): p.read_bytes() for p in (SAMPLES / case).rglob("*") if p.is_file()}
        got = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
        assert set(got) == set(want)
        differ = sorted(str(k) for k in want if want[k] != got[k])
        assert not differ, f"{case}: {len(differ)} files differ, e.g. {differ[:3]}"
