"""Slow sweep checks with real processes: Ctrl-C on the CLI leaves a valid partial sweep.csv that the same
command resumes; a Dask LocalCluster of worker processes survives a killed worker (the scheduler's retry)."""
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from ldvkit import sweep
from ldvkit.sweep import metrics as M
from ldvkit.sweep.outputs import read_csv

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def _cli(out, *extra):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    # 160 points (~10-13 s on two quiet cores): the interrupt, at the first checkpoint, always lands inside the run
    cmd = [sys.executable, "-m", "ldvkit", "sweep", "mass_ratio=0.1:1:160", "--beads", "240", "--energy-at", "10,80",
           "--jobs", "2", "-q", "-o", str(out), *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _interrupt_at_first_checkpoint(out):
    """Start the sweep, send SIGINT once its first checkpoint is on disk; (returncode, stderr, what happened)."""
    proc = _cli(out)
    t0 = time.monotonic()
    while time.monotonic() < t0 + 120:
        # the first checkpoint comes with the first result; the next waits >= 2 s, longer when the first write was
        # slow (the writes keep under ~10 % of the run), so waiting for a second one could outlast the run
        if (out / "sweep.csv").exists() and len(read_csv(out / "sweep.csv")) >= 1:
            break
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before it could be interrupted: {proc.communicate()}")
        time.sleep(0.2)
    t_sig = time.monotonic() - t0
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    n = len(read_csv(out / "sweep.csv"))
    return proc.returncode, err, (f"SIGINT at {t_sig:.2f} s, exit {proc.returncode} at {time.monotonic() - t0:.2f} s "
                                  f"with {n} of 160 rows; stderr {err!r}")


def test_ctrl_c_leaves_a_valid_partial_sweep_that_resumes(tmp_path):
    # An exit 0 with all 160 rows is a run that ended before the signal reached it (seen twice in five slow
    # suites on one machine, never when the test ran alone): tried again, up to three times, each miss a warning
    missed = []
    for attempt in range(3):
        out = tmp_path / f"sw{attempt}"
        rc, err, what = _interrupt_at_first_checkpoint(out)
        if rc == 0 and len(read_csv(out / "sweep.csv")) == 160:
            missed.append(what)
            warnings.warn(f"the interrupt missed the run, tried again: {what}")   # shown in pytest's summary
            continue
        break
    else:
        pytest.fail("the interrupt never landed inside the run:\n" + "\n".join(missed))
    assert rc == 130, what
    assert "the same command resumes" in err
    partial = read_csv(out / "sweep.csv")
    assert 1 <= len(partial) < 160 and set(partial["status"]) == {"ok"}
    again = _cli(out)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    full = read_csv(out / "sweep.csv")
    assert len(full) == 160 and set(full["status"]) == {"ok"}
    done = full.set_index("mass_ratio").loc[partial["mass_ratio"]]
    assert (done["E_lead_p80"].to_numpy() == partial["E_lead_p80"].to_numpy()).all()   # kept, not recomputed


def die_at_half(result, point):
    if point.mass_ratio == 0.5:
        os._exit(3)
    return {}


def test_dask_killed_worker_costs_only_its_point():
    pytest.importorskip("distributed")
    grid = {"mass_ratio": [1.0, 0.5, 0.3, 0.2]}
    opts = dict(n_beads=40, energy_at=[10])
    ref = sweep.run(grid, jobs=1, **opts)
    with sweep.dask_executor("local", n_workers=2) as ex:
        df = sweep.run(grid, executor=ex, metrics=list(M.DEFAULT_METRICS) + [die_at_half], **opts)
    bad = df["mass_ratio"] == 0.5
    assert list(df.loc[bad, "status"]) == ["failed"]
    assert "worker process died" in df.loc[bad, "error"].iloc[0]
    assert list(df.loc[~bad, "status"]) == ["ok"] * 3
    cols = [c for c in ref.columns if c not in ("wall_s", "n_pulses")]
    assert (df.loc[~bad, cols].to_numpy() == ref.loc[~bad, cols].to_numpy()).all()
