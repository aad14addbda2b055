"""The report's side of issue 9: every shot's whole record in summary.json and the figures.

* an unreadable file named by the manifest keeps its particle / repetition / striker velocity in
  ``shots`` and ``bad_shots``, is one record (not two), and is drawn red at its place in the inventory;
* ``stitching`` is the stitching done: "rescaled" with striker velocities, "raw" when none is known;
* the energy curve's repetition rule (summary.py docstring): ``std`` null where fewer than 2
  repetitions contribute, no error bar drawn there; a note when every window holds a gap;
* ``--window T0,T1`` reaches alignment, and summary.json / the page say which window and why.
"""
import json
import shutil

import numpy as np
import pytest

import ldvkit
import sim
from ldvkit import synth
from ldvkit.cli import main
from ldvkit.io.hdf5 import load_map
from ldvkit.plot import STATUS_CODES
from ldvkit.report import figures, quantities, tasks
from ldvkit.surface import SurfaceMap


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """AR2, 8 beads x 2 repetitions, native files with v0 in the manifest (about 2 s to generate)."""
    return synth.make_folder("AR2", tmp_path_factory.mktemp("src") / "ar2", repetitions=2, n_beads=8, seed=5)


def test_unreadable_manifest_file_keeps_its_identity(small, tmp_path):
    folder = tmp_path / "broken"
    shutil.copytree(small, folder)
    manifest = {row.split(",")[0]: row.split(",") for row in (folder / "shots.csv").read_text().splitlines()[1:]}
    name = "p03_r2.csv"
    assert name in manifest
    (folder / name).write_text("this is not a shot file\n\x00\x01garbage\n")
    out = tmp_path / "out"
    # one report for two checks: the unreadable file, and --window reaching alignment (stated in the page)
    rc = main(["report", str(folder), "-o", str(out), "-q", "--no-compare-sim", "--jobs", "1", "--window=-5e-5,8e-4"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    entries = [e for e in s["shots"] if e["file"] == name]
    assert len(entries) == 1                                       # one record per shot, created once
    (e,) = entries
    v0 = float(manifest[name][3])
    assert (e["particle"], e["repetition"], e["status"]) == (3, 2, "rejected")
    assert e["striker_velocity_m_s"] == pytest.approx(v0, abs=1e-12)
    assert e["reason"].startswith("unreadable")
    (b,) = [b for b in s["bad_shots"] if b["file"] == name]
    assert (b["particle"], b["repetition"], b["striker_velocity_m_s"], b["reason"]) == (3, 2, e["striker_velocity_m_s"],
                                                                                         e["reason"])
    assert s["n_shots"] == len(manifest) == len({x["file"] for x in s["shots"]})
    assert {"particle": 3, "repetitions": [2]} in s["missing"]           # no ok shot there ...
    assert s["unrecorded"] == []                                         # ... but recorded: not "never recorded"
    # the inventory figure draws it red (rejected) at particle 3, repetition 2; the others green
    smap = load_map(tmp_path / "out" / "stitched.h5")
    (inv,) = [t for t in tasks.early_tasks(s["shots"], smap) if t.name == "inventory"]
    grid = np.asarray(inv.kwargs["status"])
    i, j = inv.kwargs["repetitions"].index(2), inv.kwargs["particles"].index(3)
    assert grid[i, j] == STATUS_CODES["rejected"]
    assert np.sum(grid == STATUS_CODES["rejected"]) == 1 and np.sum(grid == STATUS_CODES["ok"]) == grid.size - 1
    assert s["stitching"] == "rescaled"
    # the window chosen with --window
    w = s["time_window_s"]
    assert w["rule"] == "explicit" and "explicitly" in w["reason"]
    assert w["start"] == pytest.approx(-5e-5, abs=1e-6) and w["stop"] == pytest.approx(8e-4, abs=1e-6)
    assert s["energy"]["t_s"][0] == pytest.approx(w["start"]) and s["energy"]["t_s"][-1] == pytest.approx(w["stop"])
    assert any("--window" in x for x in s["notes"])
    assert "--window=" in s["provenance"]["command"]
    assert "time window chosen with --window" in (out / "report.html").read_text()


def test_window_errors(small, tmp_path):
    with pytest.raises(ValueError, match="T0,T1"):
        ldvkit.build_report(small, tmp_path / "o2", t_window="1,2,3")
    assert main(["report", str(small), "-o", str(tmp_path / "o3"), "-q", "--window", "5e-4,1e-4"]) == 1


def test_stitching_says_estimated_when_no_striker_velocity_is_known(small, tmp_path):
    """Keysight files carry no striker velocity; without the manifest column none is known: each is estimated
    from its trigger peak and the map is rescaled with the estimates (raw only when asked for)."""
    run_dir = synth.make_folder("AR2", tmp_path / "ks", repetitions=2, n_beads=8, seed=6, format="keysight")
    rows = (run_dir / "shots.csv").read_text().splitlines()
    (run_dir / "shots.csv").write_text("\n".join(",".join(r.split(",")[:3]) for r in rows) + "\n")
    s = ldvkit.build_report(run_dir, tmp_path / "out", progress=False, compare_sim=False, jobs=1)
    assert all(e["striker_velocity_m_s"] is None and e["v0_estimated_m_s"] > 0 for e in s["shots"])
    assert s["stitching"] == "rescaled (estimated v0)"
    smap = load_map(tmp_path / "out" / "stitched.h5")
    assert smap.stitching == "rescaled (estimated v0)"
    raw = ldvkit.build_report(run_dir, tmp_path / "raw", progress=False, compare_sim=False, jobs=1, rescale=False)
    assert raw["stitching"] == "raw" and raw["options"]["rescale"] is False


def _chain_map(n_rep=3, n_beads=16):
    """A simulated AR1 chain repeated ``n_rep`` times (noise-free), on a 1 MHz grid from the impact."""
    res = sim.simulate(sim.paper_chain("AR1", n_beads=n_beads), t_end=1.2e-3, sample_rate=1e6)
    one = SurfaceMap.from_result(res)
    v = np.repeat(one.v, n_rep, axis=0)
    return SurfaceMap(one.t, one.particles, v, one.positions_m, one.masses_kg, one.heavy,
                      np.full((n_rep, one.n_p), one.v0_nominal), one.v0_nominal, one.striker_mass_kg,
                      one.bead_beta, "rescaled", np.arange(1, n_rep + 1), one.chain, {})


def test_energy_where_one_repetition_remains_has_no_error_bar():
    m = _chain_map()
    m.v[1:, 9] = np.nan                     # particle 10 only in repetition 1
    q = quantities.compute_quantities(m, what="measured")
    e = q.energy
    n, std, mean = np.asarray(e["n"]), np.asarray(e["std"], float), np.asarray(e["mean"], float)
    assert n.max() == 3 and (n == 1).any()
    assert np.all(np.isnan(std[n < 2])) and np.all(np.isfinite(std[n >= 2]))
    assert np.all(np.isfinite(mean[n == 1]))                 # the one repetition's value, documented
    assert any("one repetition only" in x for x in q.notes)
    # the figure: error bars only at times with n >= 2; the n = 1 stretch is a dotted line
    fig = figures.fig_energy(e["t_s"], mean, std, n)
    ax = fig.axes[0]
    (bars,) = ax.containers
    x_bars = bars.lines[0].get_xdata()
    t_ms = np.asarray(e["t_s"]) * 1e3
    for x in x_bars:
        assert n[int(np.argmin(np.abs(t_ms - x)))] >= 2
    assert any(line.get_linestyle() == ":" and "one repetition" in line.get_label() for line in ax.lines)


def test_energy_note_when_every_window_holds_a_gap():
    m = _chain_map()
    # each repetition lacks every 6th particle (another offset each): every window of 7 (or the shorter one
    # clipped at particle 1) holds a gap in every repetition
    for r, first in enumerate((2, 3, 4)):
        m.v[r, np.arange(first, 17, 6) - 1] = np.nan
    q = quantities.compute_quantities(m, what="measured")
    assert np.asarray(q.energy["n"]).max() == 0
    (note,) = [x for x in q.notes if "undefined at every time" in x]
    assert "repetition 1 lacks particles 2, 8, 14" in note and "repetition 3 lacks particles 4, 10, 16" in note
    assert "7 consecutive particles" in note
