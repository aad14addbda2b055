"""Time ``ldvkit report`` on the sample_data folders: cold (empty numba cache) vs warm, serial vs pool.

Each run is a fresh ``ldvkit report FOLDER -o OUT -q`` subprocess (what a user types), so imports and,
for the cold runs, the numba compilation of the simulator's kernel (``--compare-sim`` is on by default)
are included.  Cold: ``NUMBA_CACHE_DIR`` set to a new empty folder.  Prints wall times and ratios.

    python benchmarks/bench_report.py [--cases AR1 R1 AR2 R2] [--repeat 1]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(folder: Path, out: Path, *, jobs, cache_dir) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cmd = [sys.executable, "-m", "ldvkit", "report", str(folder), "-o", str(out), "-q"]
    if jobs is not None:
        cmd += ["--jobs", str(jobs)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["AR1", "R1", "AR2", "R2"])
    ap.add_argument("--repeat", type=int, default=1, help="runs of each variant (best is shown)")
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f} at start")
    print(f"{'case':5s} {'cold, auto jobs':>16s} {'warm, jobs 1':>13s} {'warm, auto jobs':>16s} {'cold/warm':>10s} "
          f"{'jobs1/auto':>11s}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm_cache = tmp / "warm_cache"
        for case in args.cases:
            folder = ROOT / "sample_data" / case
            cold, warm1, warm = [], [], []
            for k in range(args.repeat):
                cache = tmp / f"cold_{case}_{k}"
                cache.mkdir()
                cold.append(run(folder, tmp / "out", jobs=None, cache_dir=cache))
                run(folder, tmp / "out", jobs=1, cache_dir=warm_cache)          # fill the warm cache
                warm1.append(run(folder, tmp / "out", jobs=1, cache_dir=warm_cache))
                warm.append(run(folder, tmp / "out", jobs=None, cache_dir=warm_cache))
            c, w1, w = min(cold), min(warm1), min(warm)
            print(f"{case:5s} {c:15.2f}s {w1:12.2f}s {w:15.2f}s {c / w:9.2f}x {w1 / w:10.2f}x")
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
