"""The sweep's tasks (ldvkit.sweep.tasks): grouping the points into simulations, the pool's submission order,
and the warm-up that loads only the kernels the points use."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ldvkit import sweep
from ldvkit.sweep.tasks import longest_first, make_tasks, task_cost

ROOT = Path(__file__).resolve().parents[2]


def test_a_v0_axis_is_one_task_at_its_highest_v0():
    pts = sweep.resolve_points({"mass_ratio": [1.0, 0.5], "v0": [0.5, 1.2, 0.8]}, n_beads=30, energy_at=[10])
    tasks = make_tasks(pts, {p.index for p in pts})
    assert [sorted(p.index for p in t[0]) for t in tasks] == [[0, 1, 2], [3, 4, 5]]
    assert [t[1] for t in tasks] == [1.2, 1.2]
    # what is done is left out, the reference v0 stays the axis's highest
    left = make_tasks(pts, {0, 4})
    assert [[p.index for p in t[0]] for t in left] == [[0], [4]] and [t[1] for t in left] == [1.2, 1.2]
    # a damped point is simulated alone (no Hertz rescaling of a dashpot chain)
    damped = sweep.resolve_points({"damping": [0.0, 2.0]}, n_beads=30, energy_at=[10])
    assert len(make_tasks(damped, {0, 1})) == 2


def test_pool_submits_the_longest_tasks_first():
    pts = sweep.resolve_points({"n_beads": [20, 200, 60], "mass_ratio": [1.0, 0.2]}, t_end=1e-3, energy_at=[10])
    tasks = make_tasks(pts, {p.index for p in pts})
    order = longest_first(tasks)
    costs = [task_cost(t) for t in order]
    assert costs == sorted(costs, reverse=True) and sorted(map(id, order)) == sorted(map(id, tasks))
    first = order[0][0][0]
    assert first.n_beads == 200 and order[-1][0][0].n_beads == 20
    # steps x bodies: ten times the beads is about ten times the work at the same step and record length
    c = {(t[0][0].n_beads, t[0][0].mass_ratio): task_cost(t) for t in tasks}
    assert c[(200, 1.0)] / c[(20, 1.0)] == pytest.approx(201 / 21)
    # the default record length grows with the chain: the cost grows faster than the beads
    dflt = make_tasks(sweep.resolve_points({"n_beads": [20, 200]}, energy_at=[10]), {0, 1})
    assert task_cost(dflt[1]) / task_cost(dflt[0]) > 5 * 201 / 21


def test_warm_worker_loads_only_the_kernels_the_points_use():
    # a fresh interpreter: which numba dispatchers hold a compiled (cache-loaded) signature afterwards
    code = ("import json\nfrom ldvkit import sweep\nfrom ldvkit.sweep.tasks import warm_worker\nfrom sim import _kernels\n"
            "warm_worker(sweep.resolve_points({'mass_ratio': [1.0, 0.5]}, n_beads=20, energy_at=[5]))\n"
            "print(json.dumps({k: len(getattr(_kernels, k).signatures) for k in "
            "('run_rk4', 'run_rkn4', 'run_verlet', 'run_rk4_damped', 'total_energy')}))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    loaded = json.loads(p.stdout.strip().splitlines()[-1])
    assert loaded["run_rk4"] >= 1 and loaded["total_energy"] >= 1
    assert loaded["run_rkn4"] == loaded["run_verlet"] == loaded["run_rk4_damped"] == 0
