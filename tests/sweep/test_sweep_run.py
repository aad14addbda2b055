"""ldvkit.sweep.run on real executors: serial, the process pool and a Dask LocalCluster agree; outputs;
resume after an interruption; a failing point; a killed worker; the CLI's exit codes."""
import json
import os

import h5py
import numpy as np
import pandas as pd
import pytest

from ldvkit import cli, sweep
from ldvkit.sweep import metrics as M
from ldvkit.sweep.outputs import read_csv

GRID = {"mass_ratio": [1.0, 0.5, 0.3], "v0": [0.5, 1.2]}
OPTS = dict(n_beads=40, energy_at=[10, 30])


def _same(a, b):
    pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"), check_exact=False, rtol=1e-12)
    for i in range(len(a)):
        for k, v in a.attrs["arrays"][i].items():
            np.testing.assert_allclose(b.attrs["arrays"][i][k], v, rtol=1e-12)


@pytest.fixture(scope="module")
def serial():
    return sweep.run(GRID, jobs=1, **OPTS)


def test_serial_rows_and_columns(serial):
    assert len(serial) == 6
    assert list(serial.columns) == ["mass_ratio", "light_diameter_mm", "striker_mass_ratio", "v0", "n_beads",
                                    "damping", "energy_error", "E_lead_p10", "E_lead_p30", "speed_m_s",
                                    "width_particles", "n_pulses", "status", "error", "wall_s"]
    assert list(serial["status"]) == ["ok"] * 6 and list(serial["error"]) == [""] * 6
    assert list(serial["v0"]) == [0.5, 1.2] * 3 and serial["n_beads"].dtype.kind == "i"
    assert np.all(serial["wall_s"] > 0) and np.all(serial[["E_lead_p10", "speed_m_s"]].notna())


def test_pool_equals_serial(serial):
    _same(serial, sweep.run(GRID, jobs=2, **OPTS))


def test_dask_local_cluster_equals_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        df = sweep.run(GRID, executor=client.get_executor(pure=False), **OPTS)
        assert df.attrs["info"]["executor"]["kind"] == "dask"
    _same(serial, df)


def test_outputs_and_fast_resume(serial, tmp_path):
    out = tmp_path / "sw"
    df = sweep.run(GRID, jobs=1, out=out, command="test", **OPTS)
    _same(serial, df)
    assert sorted(p.name for p in out.iterdir()) == ["runs.h5", "sweep.csv", "sweep.json"]
    frame = read_csv(out / "sweep.csv")
    pd.testing.assert_frame_equal(frame, df, check_exact=True)            # full precision round trip
    info = json.loads((out / "sweep.json").read_text())
    assert info["grid"] == GRID and info["command"] == "test" and info["complete"] is True
    assert info["n_ok"] == 6 and info["settings"]["energy_at"] == [10, 30] and "numpy" in info["versions"]
    with h5py.File(out / "runs.h5") as f:
        assert list(f["row"][()]) == list(range(6)) and f["params/mass_ratio"][3] == 0.5 and f["params/v0"][3] == 1.2
        assert [s.decode() for s in f["status"][()]] == ["ok"] * 6
        h = f["arrays/peak_forces_N"]
        off = h["offsets"][()]
        np.testing.assert_array_equal(h["values"][off[3]:off[4]], df.attrs["arrays"][3]["peak_forces_N"])
        assert off[-1] == sum(a["peak_forces_N"].size for a in df.attrs["arrays"].values())
    f2, arrays, info2 = sweep.load(out)
    assert info2 == info and set(arrays) == set(range(6))
    # the same sweep again: nothing is computed, the files are the same
    before = (out / "sweep.csv").read_bytes()
    again = sweep.run(GRID, jobs=1, out=out, command="test", metrics=None, **OPTS)
    assert (out / "sweep.csv").read_bytes() == before
    _same(df, again)
    # a different sweep in the same folder is refused before anything runs
    with pytest.raises(sweep.GridError, match="different sweep"):
        sweep.run(GRID, jobs=1, out=out, n_beads=41, energy_at=[10, 30])


def test_store_maps_saves_each_whole_result(tmp_path):
    import sim
    out = tmp_path / "sw"
    df = sweep.run({"v0": [0.5, 1.0]}, n_beads=30, energy_at=[10], jobs=1, out=out, store_maps=True,
                   metrics=["energy_error"])
    assert sorted(p.name for p in (out / "maps").iterdir()) == ["000000.h5", "000001.h5"]
    r0, r1 = sim.load_result(out / "maps" / "000000.h5"), sim.load_result(out / "maps" / "000001.h5")
    assert r0.v0 == 0.5 and r1.v0 == 1.0 and r0.v.shape[0] == 30
    np.testing.assert_allclose(r0.v, r1.rescale(0.5).v, rtol=0, atol=1e-12)      # one simulation, rescaled
    assert list(df["status"]) == ["ok", "ok"]


# ------------------------------------------------------------------------------ test-only metrics
def fails_at_half(result, point):
    if point.mass_ratio == 0.5:
        raise RuntimeError("metric broke on purpose")
    return {"probe": 1.0}


def interrupt_once(result, point):
    """Ctrl-C (KeyboardInterrupt) at mass_ratio 0.3 while $SWEEP_INTERRUPT exists; logs every call."""
    with open(os.environ["SWEEP_LOG"], "a") as f:
        f.write(f"{point.index}\n")
    flag = os.environ.get("SWEEP_INTERRUPT", "")
    if point.mass_ratio == 0.3 and flag and os.path.exists(flag):
        raise KeyboardInterrupt
    return {}


def die_always(result, point):
    if point.mass_ratio == 0.5:
        os._exit(3)                      # the worker process dies without a word
    return {}


def die_once(result, point):
    marker = os.environ["SWEEP_MARKER"]
    if point.mass_ratio == 0.5 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(3)
    return {}


def test_failing_point_is_recorded_and_the_rest_goes_on(serial):
    df = sweep.run(GRID, jobs=2, metrics=list(M.DEFAULT_METRICS) + [fails_at_half], **OPTS)
    bad = df["mass_ratio"] == 0.5
    assert list(df.loc[bad, "status"]) == ["failed"] * 2
    assert all(e == "RuntimeError: metric broke on purpose" for e in df.loc[bad, "error"])
    assert df.loc[bad, "E_lead_p10"].isna().all() and df.loc[bad, "probe"].isna().all()
    assert list(df.loc[~bad, "status"]) == ["ok"] * 4 and (df.loc[~bad, "probe"] == 1.0).all()
    cols = [c for c in serial.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(df.loc[~bad, cols], serial.loc[~bad, cols], rtol=1e-12, check_dtype=False)


def test_failing_simulation_fails_its_points_only(monkeypatch):
    import sim
    real = sim.simulate

    def flaky(chain, *a, **k):
        if abs(chain.masses[1] / chain.masses[0] - 0.5) < 1e-9:
            raise RuntimeError("integrator blew up on purpose")
        return real(chain, *a, **k)

    monkeypatch.setattr(sim, "simulate", flaky)
    df = sweep.run(GRID, jobs=1, **OPTS)                      # serial: the patch is seen in this process
    assert list(df["status"]) == ["ok", "ok", "failed", "failed", "ok", "ok"]
    assert set(df.loc[df["status"] == "failed", "error"]) == {"RuntimeError: integrator blew up on purpose"}


def test_resume_after_interruption(tmp_path, monkeypatch, serial):
    out, log, flag = tmp_path / "sw", tmp_path / "calls.log", tmp_path / "interrupt"
    flag.touch()
    monkeypatch.setenv("SWEEP_LOG", str(log))
    monkeypatch.setenv("SWEEP_INTERRUPT", str(flag))
    metrics = list(M.DEFAULT_METRICS) + [interrupt_once]
    with pytest.raises(KeyboardInterrupt):
        sweep.run(GRID, jobs=1, out=out, metrics=metrics, **OPTS)
    partial = read_csv(out / "sweep.csv")                      # valid, holds the points finished before
    assert len(partial) == 4 and list(partial["status"]) == ["ok"] * 4
    assert json.loads((out / "sweep.json").read_text())["complete"] is False
    flag.unlink()
    log.write_text("")
    df = sweep.run(GRID, jobs=1, out=out, metrics=metrics, **OPTS)
    assert sorted(int(x) for x in log.read_text().split()) == [4, 5]      # only the points not yet done
    _same(serial, df)
    assert json.loads((out / "sweep.json").read_text())["complete"] is True


def test_killed_worker_costs_only_its_point(serial):
    df = sweep.run(GRID, jobs=2, metrics=list(M.DEFAULT_METRICS) + [die_always], **OPTS)
    bad = df["mass_ratio"] == 0.5
    assert list(df.loc[bad, "status"]) == ["failed"] * 2          # one task: the v0 axis of that point
    assert all("worker process died" in e for e in df.loc[bad, "error"])
    assert list(df.loc[~bad, "status"]) == ["ok"] * 4
    pd.testing.assert_frame_equal(df.loc[~bad].drop(columns="wall_s"), serial.loc[~bad].drop(columns="wall_s"),
                                  rtol=1e-12, check_dtype=False)


def test_killed_worker_among_many_tasks():
    """Eight tasks on two workers: the pool is replaced, the tasks that were in a worker run alone once more,
    the rest go back to a fresh pool; only the killer's point fails."""
    grid = {"mass_ratio": [0.5, 1.0, 0.9, 0.8, 0.7, 0.6, 0.4, 0.3]}           # the killer is dispatched first
    df = sweep.run(grid, jobs=2, metrics=["energy_error", die_always], n_beads=30, energy_at=[10])
    assert list(df["status"]) == ["failed"] + ["ok"] * 7
    assert df["energy_error"].notna().sum() == 7


def test_killed_worker_is_retried_once(tmp_path, monkeypatch, serial):
    monkeypatch.setenv("SWEEP_MARKER", str(tmp_path / "died"))
    df = sweep.run(GRID, jobs=2, metrics=list(M.DEFAULT_METRICS) + [die_once], **OPTS)
    assert (tmp_path / "died").exists()                           # it did die once
    _same(serial, df)


def test_pool_broken_while_its_tasks_are_handed_out(monkeypatch):
    """A worker that dies before every task is submitted breaks the pool inside ``submit`` itself (seen in CI's
    stress test): the tasks submitted so far and the rest are all retried, none lost, none failed."""
    import contextlib
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool
    from ldvkit.sweep import executors

    pools = []

    class Pool:
        def __init__(self):
            self.n, self.broken = 0, len(pools) == 0           # the first pool breaks at its third submit
            self.futures = []

        def submit(self, fn, *args):
            self.n += 1
            f = Future()
            if self.broken and self.n >= 3:
                for g in self.futures:                          # what a real broken pool does to the queued ones
                    g.set_exception(BrokenProcessPool("a child process terminated abruptly"))
                raise BrokenProcessPool("a child process terminated abruptly")
            if self.broken:
                self.futures.append(f)
            else:
                f.set_result(fn(*args))
            return f

    @contextlib.contextmanager
    def fake_use_pool(jobs):
        pools.append(Pool())
        yield pools[-1]

    monkeypatch.setattr(executors, "use_pool", fake_use_pool)
    grid = {"mass_ratio": [1.0, 0.9, 0.8, 0.7, 0.6, 0.5]}
    df = sweep.run(grid, jobs=2, metrics=["energy_error"], n_beads=30, energy_at=[10])
    assert list(df["status"]) == ["ok"] * 6 and df["energy_error"].notna().all()
    assert len(pools) >= 2 and pools[0].n == 3


# ------------------------------------------------------------------------------------------ CLI
def test_cli_exit_codes(tmp_path, monkeypatch, capsys):
    args = ["sweep", "mass_ratio=1,0.5", "--beads", "30", "--energy-at", "10", "--jobs", "1", "-q"]
    assert cli.main(args + ["-o", str(tmp_path / "a")]) == 0
    df = read_csv(tmp_path / "a" / "sweep.csv")
    assert list(df["mass_ratio"]) == [1.0, 0.5] and list(df["status"]) == ["ok", "ok"]
    assert cli.main(args + ["-o", str(tmp_path / "a")]) == 0                 # resumed: nothing to do
    for bad in (["mass_ratio=-1"], ["nope=1"], ["v0=1,2", "damping=3"], ["mass_ratio=1:2"]):
        code = cli.main(["sweep", *bad, "--beads", "30", "--energy-at", "10", "-o", str(tmp_path / "b"), "-q"])
        assert code == 2
        assert "refused" in capsys.readouterr().err
        assert not (tmp_path / "b").exists()                                  # nothing ran, nothing written
    monkeypatch.setitem(M.METRICS, "energy_error", fails_at_half)
    assert cli.main(args + ["-o", str(tmp_path / "c")]) == 1
    df = read_csv(tmp_path / "c" / "sweep.csv")
    assert list(df["status"]) == ["ok", "failed"]


_FIGURE_SCRIPT = """
import os, signal, sys
from pathlib import Path
from ldvkit import sweep
from ldvkit._pool import Helper
from ldvkit.commands.sweep import _draw, _prepare_figure
out = Path(sys.argv[1])
df = sweep.run({"mass_ratio": [1.0, 0.5]}, n_beads=30, energy_at=[10], jobs=1)
_draw(None, out / "here.png", df)
with Helper(_prepare_figure) as h:
    _draw(h, out / "helper.png", df)
    os.kill(h._proc.pid, signal.SIGKILL)
    h._proc.join()
    _draw(h, out / "after.png", df)                  # the helper died: drawn here
"""


def test_cli_sweep_png_is_the_same_from_the_figure_helper(tmp_path):
    # with workers the CLI draws sweep.png in a helper process forked at its start; with --jobs 1 here
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    args = ["sweep", "mass_ratio=1,0.5", "--beads", "30", "--energy-at", "10", "-q"]
    for jobs in ("1", "2"):
        p = subprocess.run([sys.executable, "-m", "ldvkit", *args, "--jobs", jobs, "-o", str(tmp_path / jobs)],
                           capture_output=True, text=True, env=env, timeout=300)
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "1" / "sweep.png").read_bytes() == (tmp_path / "2" / "sweep.png").read_bytes()
    p = subprocess.run([sys.executable, "-c", _FIGURE_SCRIPT, str(tmp_path)], capture_output=True, text=True,
                       env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    png = [(tmp_path / f"{k}.png").read_bytes() for k in ("here", "helper", "after")]
    assert png[0] == png[1] == png[2] and png[0].startswith(b"\x89PNG")
