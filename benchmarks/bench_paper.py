"""Time ``ldvkit paper``: the full run and ``--quick``, with 1 and 2 workers, each a fresh process.

Each run is a fresh ``ldvkit paper -o OUT -q -j N [--quick]`` subprocess (what a user types); its CPU
time (the run and its worker processes, from ``getrusage``) is printed beside the wall time, since on
a machine shared with other jobs the wall time says more about the load than about the code.  "Cold":
``NUMBA_CACHE_DIR`` set to a new empty folder (the simulator's kernels compile once in the parent,
``sim.warmup()``, before the workers fork); "warm": the cache filled by an earlier run.  Prints wall
times, the per-stage split the run records in ``data.h5``'s page, and the 1-worker / 2-worker ratio.

Targets (issue 11): the full run under 3 minutes cold on a 2-core machine, about 2x faster with 2
workers than with 1; ``--quick`` under 30 s.

    python benchmarks/bench_paper.py                # quick j1, quick j2 (cold), full j2 (cold)
    python benchmarks/bench_paper.py --full-j1      # also the full run on one worker (~2x longer)
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(out: Path, *, jobs: int, quick: bool, cache_dir: Path) -> tuple[float, dict]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cmd = [sys.executable, "-m", "ldvkit", "paper", "-o", str(out), "-q", "-j", str(jobs)]
    if quick:
        cmd.append("--quick")
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)      # the run and its workers
    html = (out / "paper.html").read_text(encoding="utf-8")
    m = re.search(r"timings \(s\)</td><td>(\{.*?\})</td>", html)
    stages = json.loads(m.group(1).replace("&quot;", '"')) if m else {}
    claims = json.loads((out / "claims.json").read_text())
    stages["claims_passed"] = f"{sum(c['pass'] for c in claims)}/{len(claims)}"
    stages["cpu_s"] = round(cpu, 1)
    return wall, stages


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full-j1", action="store_true", help="also time the full run on one worker")
    ap.add_argument("--skip-full", action="store_true", help="only the --quick runs")
    ap.add_argument("--only", choices=("quick", "full"), default=None,
                    help="one variant only: quick or full, 2 workers, cold")
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f} at start (a shared machine inflates times)")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm = tmp / "warm_cache"
        variants = [("quick", 1, True, "warm"), ("quick", 2, True, "warm"), ("quick", 2, True, "cold")]
        if args.only:
            variants = [(args.only, 2, args.only == "quick", "cold")]
        elif not args.skip_full:
            variants.append(("full", 2, False, "cold"))
            if args.full_j1:
                variants.append(("full", 1, False, "warm"))
        if not args.only:
            run(tmp / "fill", jobs=2, quick=True, cache_dir=warm)          # fill the warm cache
        for name, jobs, quick, cache in variants:
            cdir = warm if cache == "warm" else Path(tempfile.mkdtemp(dir=tmp))
            wall, stages = run(tmp / f"out_{name}_{jobs}_{cache}", jobs=jobs, quick=quick, cache_dir=cdir)
            rows.append((name, jobs, cache, wall, stages))
            print(f"{name:5s} jobs {jobs} {cache:4s}: {wall:7.1f} s wall, {stages.pop('cpu_s'):6.1f} s CPU, load "
                  f"{os.getloadavg()[0]:.1f}   claims {stages.pop('claims_passed')}   stages {json.dumps(stages)}",
                  flush=True)
    t = {(n, j, c): w for n, j, c, w, _ in rows}
    if ("quick", 1, "warm") in t and ("quick", 2, "warm") in t:
        print(f"quick: 1 worker / 2 workers = {t[('quick', 1, 'warm')] / t[('quick', 2, 'warm')]:.2f}")
    if ("full", 1, "warm") in t and ("full", 2, "cold") in t:
        print(f"full: 1 worker (warm) / 2 workers (cold) = {t[('full', 1, 'warm')] / t[('full', 2, 'cold')]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
