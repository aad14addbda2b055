"""The report on each ``sample_data`` folder writes the same summary.json numbers as before the
issue 13 redesign (tests/data/sample_reports_baseline.json, made at commit ce6002d with
``ldvkit report sample_data/X -o OUT -q``).

What is compared (10 significant digits stored):

The redesign must not change a number: with the former default time window (``t_window="auto"``,
-0.1..1.5 ms) every number below is compared. With today's default window (issue 9: the span every
record covers, -0.2..1.8 ms here) the grid grows: shots, energy at the common times and pulse speed
are compared; the solitary-wave width (a mean over every frame of the map) is not, since more frames
enter it.

* every shot's file, particle, repetition, status, impact moment (1e-12 s) and striker velocity;
* the ok particles, repetitions, stitching;
* the leading-pulse energy (every 8th grid sample): mean and std to 1e-7 relative (+1e-12), ``n``
  exactly, at every stored time the new grid also holds (>= 95 % of them);
* pulse speed and its profile, solitary-wave width, E0, nominal v0.

R1 with the former window runs in the default suite (about 10-20 s); the rest under ``-m slow``.
"""
import json
from pathlib import Path

import numpy as np
import pytest

import ldvkit

ROOT = Path(__file__).resolve().parents[1]
BASE = json.loads((ROOT / "tests" / "data" / "sample_reports_baseline.json").read_text())["folders"]


def _close(a, b, rtol=1e-7, atol=1e-12):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= atol + rtol * abs(b)


def check_folder(name, tmp_path, t_window="auto"):
    base = BASE[name]
    s = ldvkit.build_report(ROOT / "sample_data" / name, tmp_path / name, progress=False, compare_sim=False,
                            jobs=1, t_window=t_window)
    assert s["n_shots"] == base["n_shots"]
    assert s["particles"] == base["particles"]
    assert s["repetitions"] == base["repetitions"]
    assert s["stitching"] == base["stitching"]
    got = {sh["file"]: sh for sh in s["shots"]}
    assert len(got) == len(base["shots"])
    for file, p, r, status, t_imp, v0 in base["shots"]:
        sh = got[file]
        assert (sh["particle"], sh["repetition"], sh["status"]) == (p, r, status), file
        assert _close(sh["impact_time_s"], t_imp, rtol=1e-9, atol=1e-12), (file, sh["impact_time_s"], t_imp)
        assert _close(sh["striker_velocity_m_s"], v0, rtol=1e-9), file
    e, be = s["energy"], base["energy"]
    assert e["window_particles"] == be["window_particles"]
    assert e["particles"] == be["particles"]
    t = np.asarray(e["t_s"], float)
    matched = 0
    for tb, mb, sb, nb in zip(be["t_s"], be["mean"], be["std"], be["n"]):
        i = int(np.argmin(np.abs(t - tb)))
        if abs(t[i] - tb) > 1e-9:
            continue
        matched += 1
        assert e["n"][i] == nb, (tb, e["n"][i], nb)
        assert _close(e["mean"][i], mb), (tb, e["mean"][i], mb)
        assert _close(e["std"][i], sb), (tb, e["std"][i], sb)
    assert matched >= 0.95 * len(be["t_s"])
    assert _close(s["pulse_speed_m_s"], base["pulse_speed_m_s"])
    if t_window == "auto":
        assert _close(s["wavelength_particles"], base["wavelength_particles"])
    else:
        assert np.isfinite(s["wavelength_particles"])
    assert s["pulse_speed_profile"]["particle"] == base["pulse_speed_profile"]["particle"]
    for a, b in zip(s["pulse_speed_profile"]["speed_m_s"], base["pulse_speed_profile"]["speed_m_s"]):
        assert _close(a, b)
    assert _close(s["E0_J"], base["E0_J"])
    assert s["v0_nominal_m_s"] == base["v0_nominal_m_s"]


def test_r1_report_numbers_unchanged(tmp_path):
    check_folder("R1", tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["AR1", "AR2", "R2"])
def test_sample_report_numbers_unchanged(name, tmp_path):
    check_folder(name, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["AR1", "R1", "AR2", "R2"])
def test_sample_report_numbers_on_the_default_window(name, tmp_path):
    check_folder(name, tmp_path, t_window=None)
