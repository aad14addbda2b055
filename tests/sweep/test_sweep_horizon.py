"""Sweep metrics on a record too short for them (issue 21, item 2): computed on what they say, the same beads
along a v0 axis (so the Hertz law V ~ v0^(1/5) holds exactly), or NaN with the reason; a warning first."""
import json

import numpy as np
import pytest

from ldvkit import sweep
from ldvkit.sweep import metrics as M
from ldvkit.sweep.runner import run_task

# the issue's example: at 3.5 ms the slow points' leading pulse has not crossed 80 % of the 164-bead chain
GRID = {"v0": [0.5, 0.75, 1.0, 1.25, 1.5], "mass_ratio": [1.0]}
OPTS = dict(n_beads=164, t_end=3.5e-3)


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    out = tmp_path_factory.mktemp("short") / "sw"
    with pytest.warns(sweep.SweepWarning) as caught:
        df = sweep.run(GRID, jobs=1, out=out, **OPTS)
    return df, json.loads((out / "sweep.json").read_text()), [str(w.message) for w in caught], out


def test_v0_axis_speeds_follow_the_hertz_law_exactly(short):
    df, _, _, _ = short
    assert list(df["status"]) == ["ok"] * 5
    ratio = (df["speed_m_s"] / df["v0"] ** 0.2).to_numpy()
    assert np.all(np.isfinite(ratio))
    assert np.ptp(ratio) / ratio.mean() < 1e-12               # was 2.5e-3: other beads at the slow points
    w = df["width_particles"].to_numpy()
    assert np.all(np.isfinite(w)) and np.ptp(w) < 1e-12 * w.mean()   # the width is v0-free


def test_sweep_json_names_the_beads_and_the_reasons(short):
    df, info, _, _ = short
    n = 164
    groups = info["metric_beads"]["speed_m_s"]
    assert len(groups) == 1 and groups[0]["points"] == [0, 1, 2, 3, 4]       # the same beads at every v0
    first, last = groups[0]["beads"]
    assert first == int(np.ceil(0.2 * n)) and 3 <= last - first + 1 and last < int(0.8 * n)   # cut short
    assert len(info["metric_beads"]["width_particles"]) == 1
    # n_pulses needs the contact at 3/4 of the chain: not reached in 3.5 ms, so NaN with the reason
    assert df["n_pulses"].isna().all()
    for i in range(5):
        assert "n_pulses" in info["notes"][str(i)] and "the count needs bead" in info["notes"][str(i)]["n_pulses"]
        assert "speed_m_s" not in info["notes"][str(i)]


def test_a_too_short_record_is_a_warning_before_the_run(short):
    _, _, messages, _ = short
    named = {m.split(" is too short for ")[1].split(" ")[0] for m in messages}
    assert named == {"speed_m_s", "width_particles", "n_pulses"}
    assert all("at 5 of 5 points" in m for m in messages)
    with warnings_as_errors():                               # a long enough record: no warning
        sweep.run({"v0": [0.5, 1.5], "mass_ratio": [1.0]}, jobs=1, n_beads=40, t_end=3e-3,
                  metrics=["speed_m_s", "width_particles"])


def test_the_speed_is_the_fit_over_the_beads_it_names(short):
    """Synthetic truth: a record long enough for the whole chain (the axis's simulated v0, 1.5 m/s: the same
    samples up to 3.5 ms), fitted over the beads the short sweep names, gives the short sweep's speed (the
    short record's peaks are complete)."""
    df, info, _, _ = short
    first, last = info["metric_beads"]["speed_m_s"][0]["beads"]
    p = sweep.resolve_points({"v0": [1.5], "mass_ratio": [1.0]}, n_beads=164, t_end=12e-3)[0]
    res = run_task([p], [], p.v0, store_maps=True)[0]["result"]
    t_arr = M.passage(res).half_max_s              # the report's arrival rule (README, "Which pulse speed")
    x = res.chain.positions[first - 1:last]
    slope = np.polyfit(x, t_arr[first - 1:last], 1)[0]
    assert df["speed_m_s"].iloc[4] == pytest.approx(1.0 / slope, rel=1e-12)
    # and the whole 20-80 % range of the long record gives a (slightly) different speed: it says so too
    full = M.pulse_speed(res, p)
    assert full[M.BEADS_KEY]["speed_m_s"] == [int(np.ceil(0.2 * 164)), int(np.floor(0.8 * 164))]


def test_resume_keeps_the_beads_and_notes(short):
    _, info, _, out = short
    with pytest.warns(sweep.SweepWarning):                   # the same command: the same warnings
        df2 = sweep.run(GRID, jobs=1, out=out, **OPTS)         # nothing left to compute
    again = json.loads((out / "sweep.json").read_text())
    assert again["metric_beads"] == info["metric_beads"] and again["notes"] == info["notes"]
    assert list(df2["status"]) == ["ok"] * 5


def test_no_passed_bead_in_range_is_nan_with_a_reason():
    with pytest.warns(sweep.SweepWarning) as caught:
        df = sweep.run({"mass_ratio": [1.0]}, jobs=1, n_beads=100, t_end=4e-4, energy_at=[10, 80],
                       metrics=["speed_m_s", "E_lead"])
    assert sorted(str(w.message).split(" is too short for ")[1].split(" ")[0] for w in caught) == \
        ["E_lead", "speed_m_s"]
    assert df["status"].iloc[0] == "ok"
    assert np.isnan(df["speed_m_s"].iloc[0]) and np.isnan(df["E_lead_p80"].iloc[0])
    assert np.isfinite(df["E_lead_p10"].iloc[0])
    notes = df.attrs["info"]["notes"]["0"]
    assert "the fit needs 3 of beads 20-80" in notes["speed_m_s"]
    assert "E_lead_p80 needs particle 80 passed" in notes["E_lead_p80"]


class warnings_as_errors:
    def __enter__(self):
        import warnings
        self._cm = warnings.catch_warnings()
        self._cm.__enter__()
        warnings.simplefilter("error", sweep.SweepWarning)

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def test_cli_prints_the_warning_as_one_line_before_the_run(tmp_path, capsys):
    from ldvkit.cli import main
    code = main(["sweep", "v0=0.5,1.5", "mass_ratio=1", "--beads", "60", "--t-end", "6e-4", "--energy-at", "10",
                 "--jobs", "1", "-q", "-o", str(tmp_path / "sw")])
    err = capsys.readouterr().err
    assert code == 0
    lines = [x for x in err.splitlines() if x.startswith("ldvkit sweep: warning: t_end = 0.0006 s is too short for ")]
    assert {x.split(" too short for ")[1].split(" ")[0] for x in lines} >= {"speed_m_s", "n_pulses"}
    assert "SweepWarning" not in err                          # one line each, no Python warning format
