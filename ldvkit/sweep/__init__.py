"""Parameter sweeps of struck Hertzian chains on a real executor (process pool, or Dask for clusters).

Public API::

    from ldvkit import sweep
    df = sweep.run({"mass_ratio": [0.2, 0.59, 1.0], "v0": [0.5, 0.94]}, case="R1", n_beads=300,
                   out="sweep_out")                       # pandas.DataFrame, one row per point
    with sweep.dask_executor("local", n_workers=2) as ex:  # or "tcp://host:8786"
        df = sweep.run(["mass_ratio=0.1:1:100"], executor=ex)
    frame, arrays, info = sweep.load("sweep_out")          # sweep.csv, runs.h5, sweep.json

Modules: :mod:`.grid` (``NAME=VALUES`` parsing, the product grid, refusals), :mod:`.metrics` (the
metric registry, computed in the worker from a ``sim.Result``), :mod:`.tasks` (what a worker runs: one
simulation and its points' metrics), :mod:`.executors` (this process, the local process pool, Dask; a dead
worker's tasks), :mod:`.book` (what is done, the checkpoints of OUT, resume), :mod:`.runner` (:func:`run`,
which ties them together), :mod:`.outputs` (the files in OUT). ``sim`` knows nothing of this package or
of Dask.
"""
from .executors import dask_executor
from .grid import PARAMETERS, GridError, Point, SweepWarning, parse_grid, parse_values, resolve_points
from .metrics import DEFAULT_METRICS, METRICS, default_t_end, first_passage, register_metric
from .outputs import load, read_runs
from .runner import run
from .tasks import run_task

__all__ = ["run", "dask_executor", "load", "read_runs", "run_task", "PARAMETERS", "GridError", "SweepWarning", "Point",
           "parse_grid", "parse_values", "resolve_points", "METRICS", "DEFAULT_METRICS", "register_metric",
           "default_t_end", "first_passage"]
