"""End-to-end wall times of the ``ldvkit`` command line (issue 21, item 1), each command a fresh process.

Run:  python benchmarks/bench_cli.py [--repeat 3] [--quick] [--only sweep] [--baseline /path/to/other/checkout]

Every command runs as ``python -m ldvkit ...`` with ``PYTHONPATH`` set to the tree under test (this checkout;
with ``--baseline`` also another one, e.g. the main branch before the change, interleaved with it in the same
run, so both see the same machine load). Best of ``--repeat`` each. Targets (issue 21):

* ``import ldvkit`` < 0.5 s; ``ldvkit --help`` and ``ldvkit sweep --help`` < 0.3 s (``python -c pass`` is
  printed beside them: the interpreter's own start);
* ``ldvkit inspect FILE`` on one CSV (``sample_data/R1/p01_r1.csv.gz``) < 0.8 s;
* ``ldvkit sweep mass_ratio=0.3:0.65:8 --beads 300 --t-end 0.02 -o OUT``: ``--jobs 2`` at least 1.5x faster than
  ``--jobs 1`` (fresh OUT each time; the rows' ``wall_s`` sum, the simulation and metric work, is printed too);
  the same command re-run on its finished OUT < 0.6 s;
* ``ldvkit report sample_data/R1 -o OUT`` (warm: numba cache filled by a first, untimed run) within 1 s of the
  ``total_s`` its own ``summary.json`` reports (skipped with ``--quick``).

The machine's load average is printed before and after: on a shared machine single numbers scatter; the
ratios of interleaved best times are the figures to read. Beside each wall time, the CPU seconds (user +
system) of the command and of its waited-for children (the pool's workers): much less sensitive to the
load of other processes than the wall time, so they show the fixed cost on a busy machine.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ["sweep", "mass_ratio=0.3:0.65:8", "--beads", "300", "--t-end", "0.02", "-q"]
CSV_FILE = ROOT / "sample_data" / "R1" / "p01_r1.csv.gz"
REPORT_FOLDER = ROOT / "sample_data" / "R1"


def _env(tree):
    return dict(os.environ, PYTHONPATH=str(tree))


def _children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(tree, args, *, module=True):
    """(wall, CPU) seconds of ``python -m ldvkit ARGS`` (or ``python -c ARGS[0]``) in a fresh process."""
    cmd = [sys.executable, "-m", "ldvkit", *args] if module else [sys.executable, "-c", args[0]]
    c = _children_cpu()
    t = time.perf_counter()
    p = subprocess.run(cmd, env=_env(tree), cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                       text=True)
    wall = time.perf_counter() - t
    if p.returncode not in (0,):
        raise SystemExit(f"{' '.join(cmd)} (PYTHONPATH={tree}) failed with {p.returncode}:\n{p.stderr[-2000:]}")
    return wall, _children_cpu() - c


def sweep_work_s(out):
    with open(Path(out) / "sweep.csv", newline="") as f:
        return sum(float(r["wall_s"]) for r in csv.DictReader(f))


def load():
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one repeat, no report")
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout to time beside this one")
    ap.add_argument("--only", choices=["sweep"], default=None,
                    help="time only the sweep commands (--jobs 1, --jobs 2, the finished re-run)")
    a = ap.parse_args(argv)
    only_sweep = a.only == "sweep"
    repeat = 1 if a.quick else a.repeat
    trees = {"this": ROOT}
    if a.baseline is not None:
        trees["baseline"] = a.baseline.resolve()
    tmp = Path(tempfile.mkdtemp(prefix="bench_cli_"))
    best, cpu = {}, {}

    def note(name, tree_name, value):
        key = (name, tree_name)
        wall, c = value if isinstance(value, tuple) else (value, float("nan"))
        best[key] = min(best.get(key, float("inf")), wall)
        if c == c:                                  # (a difference of walls has no CPU figure)
            cpu[key] = min(cpu.get(key, float("inf")), c)

    print(f"{os.cpu_count()} cores, {load()} (before); best of {repeat}, trees: "
          + ", ".join(f"{k}={v}" for k, v in trees.items()))
    work = {}
    try:
        # warm every tree's numba cache (sim kernels; the report's align kernels) once, untimed
        for name, tree in trees.items():
            run(tree, ["sweep", "mass_ratio=1", "--beads", "100", "--t-end", "0.002", "-q", "-o", str(tmp / f"warm_{name}"),
                      "--jobs", "1"])
            if not (a.quick or only_sweep):
                run(tree, ["report", str(REPORT_FOLDER), "-o", str(tmp / f"warm_report_{name}"), "-q"])
        for k in range(repeat):
            for name, tree in trees.items():
                if not only_sweep:
                    note("python -c pass", name, run(tree, ["pass"], module=False))
                    note("import ldvkit", name, run(tree, ["import ldvkit"], module=False))
                    note("ldvkit --help", name, run(tree, ["--help"]))
                    note("ldvkit sweep --help", name, run(tree, ["sweep", "--help"]))
                    note("ldvkit inspect CSV", name, run(tree, ["inspect", str(CSV_FILE)]))
                for jobs in (1, 2):
                    out = tmp / f"sw_{name}_{jobs}_{k}"
                    note(f"sweep --jobs {jobs}", name, run(tree, [*SWEEP, "-o", str(out), "--jobs", str(jobs)]))
                    work[(name, jobs)] = min(work.get((name, jobs), float("inf")), sweep_work_s(out))
                note("sweep re-run (finished)", name,
                     run(tree, [*SWEEP, "-o", str(tmp / f"sw_{name}_1_{k}"), "--jobs", "1"]))
                if not (a.quick or only_sweep):
                    out = tmp / f"report_{name}_{k}"
                    wall, c = run(tree, ["report", str(REPORT_FOLDER), "-o", str(out), "-q"])
                    total = json.loads((out / "summary.json").read_text())["timings_s"]["total_s"]
                    note("report R1 (warm)", name, (wall, c))
                    note("report R1 wall - total_s", name, wall - total)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    targets = {"import ldvkit": ("<", 0.5), "ldvkit --help": ("<", 0.3), "ldvkit sweep --help": ("<", 0.3),
               "ldvkit inspect CSV": ("<", 0.8), "sweep re-run (finished)": ("<", 0.6),
               "report R1 wall - total_s": ("<", 1.0)}
    names = list(dict.fromkeys(n for n, _ in best))
    head = f"{'command (wall, CPU)':28s}" + "".join(f"{t:>20s}" for t in trees) \
        + ("   ratio" if len(trees) > 1 else "") + "   target"
    print(head)
    for n in names:
        vals = [best.get((n, t), float("nan")) for t in trees]
        cpus = [cpu.get((n, t), float("nan")) for t in trees]
        line = f"{n:28s}" + "".join(f"{v:9.3f} s ({c:6.3f} s)" if c == c else f"{v:9.3f} s" + " " * 11
                                    for v, c in zip(vals, cpus))
        if len(trees) > 1:
            line += f"  {vals[1] / vals[0]:5.2f}x"
        if n in targets:
            op, lim = targets[n]
            line += f"   {op} {lim} s: {'ok' if vals[0] < lim else 'MISSED'}"
        print(line)
    for t in trees:
        s1, s2 = best[("sweep --jobs 1", t)], best[("sweep --jobs 2", t)]
        print(f"[{t}] sweep --jobs 1 / --jobs 2 = {s1 / s2:.2f}x (target >= 1.5x: "
              f"{'ok' if s1 / s2 >= 1.5 else 'MISSED'}); rows' wall_s sum {work[(t, 1)]:.2f} s (jobs 1), "
              f"{work[(t, 2)]:.2f} s (jobs 2); wall outside the rows with --jobs 1: {s1 - work[(t, 1)]:.2f} s")
    print(load() + " (after)")


if __name__ == "__main__":
    main()
