"""The report on every sample_data folder writes the same summary.json as before the issue-20
redesign (tests/data/refactor_baseline.json.gz, made at d01db45): every leaf, numbers to 1e-9
relative. The quick paper's claims.json is compared in test_paper.py (it reuses that file's run).

R1 runs in the default suite (about 10 s); the other four folders under ``-m slow``.
"""
import json

import pytest

import ldvkit
from _baseline import compare, load, strip
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE = load()


def _check(name, tmp_path):
    ldvkit.build_report(ROOT / "sample_data" / name, tmp_path / name, progress=False, jobs=1)
    got = strip(json.loads((tmp_path / name / "summary.json").read_text()))
    diff = compare(got, BASE["folders"][name])
    assert not diff, f"{name}: {len(diff)} leaves differ from the baseline:\n" + "\n".join(diff[:20])


def test_r1_summary_unchanged(tmp_path):
    _check("R1", tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["AR1", "AR1_dissipative", "AR2", "R2"])
def test_summary_unchanged(name, tmp_path):
    _check(name, tmp_path)


def test_compare_sees_a_change():
    want = {"a": [1.0, 2.0], "b": {"c": "x"}, "d": True}
    assert compare(want, want) == []
    assert compare({"a": [1.0, 2.0 + 1e-6], "b": {"c": "x"}, "d": True}, want) == ["a/1: 2.000001 != 2.0"]
    assert compare({"a": [1.0], "b": {"c": "y"}, "d": 1}, want) == ["a: length 1 != 2", "b/c: 'y' != 'x'",
                                                                    "d: 1 != True"]
    assert compare({"a": [1.0, 2.5], "b": {"c": "x"}, "d": True}, want, allowed=("a",)) == []
    # a lag in samples within 1e-6 sample and an energy spread within 1e-12 pass (another CPU's rounding); beyond
    # those floors, or elsewhere, not
    base = {"shots": [{"xcorr_lag_samples": 1e-4}], "t_s": 1e-4, "energy": {"std": [1.7e-5], "mean": [1.7e-5]}}
    assert compare({"shots": [{"xcorr_lag_samples": 1e-4 + 5e-7}], "t_s": 1e-4,
                    "energy": {"std": [1.7e-5 + 5e-13], "mean": [1.7e-5]}}, base) == []
    assert compare({"shots": [{"xcorr_lag_samples": 1e-4 + 2e-6}], "t_s": 1e-4 + 5e-13,
                    "energy": {"std": [1.7e-5 + 2e-12], "mean": [1.7e-5 + 5e-13]}}, base) == [
        "shots/0/xcorr_lag_samples: 0.000102 != 0.0001", "t_s: 0.0001000000005 != 0.0001",
        "energy/std/0: 1.7000002e-05 != 1.7e-05", "energy/mean/0: 1.70000005e-05 != 1.7e-05"]
