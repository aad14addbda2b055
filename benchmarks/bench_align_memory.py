"""Benchmark: memory held and peak while aligning and stitching one folder, two code trees side by side.

    python benchmarks/bench_align_memory.py FOLDER [TREE ...]

Each TREE (a checkout of ldvkit; default: this one) runs in its own child process: the folder is read
(``io.read_folder``, not counted), six shots are processed to warm imports and kernels, then ``align.process(t_window=None)`` (the span the records cover) + ``stitch.stitch`` run under ``tracemalloc``
(numpy registers its buffers there).  Printed per tree: the peak traced memory during align + stitch,
what the Processed and the map still hold afterwards (traced, and as the growth of the resident
set), in units of the stitched map's float64 size,
and the wall time.  The raw ShotSet (held by the caller) is not counted.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, sys, time, tracemalloc
from ldvkit.io import read_folder
from ldvkit import align, stitch
ss = read_folder(sys.argv[1])
raw = sum(s.time.nbytes + sum(a.nbytes for a in s.channels.values()) for s in ss.shots)
stitch.stitch(align.process(ss[:6], t_window=None))    # warm: imports, compiled kernels, tables
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096
rss0 = rss()
tracemalloc.start()
t0 = time.perf_counter()
P = align.process(ss, t_window=None)        # the span the records cover (in both old and new trees)
m = stitch.stitch(P)
wall = time.perf_counter() - t0
held, peak = tracemalloc.get_traced_memory()
print(json.dumps({"peak": peak, "held": held, "rss_held": rss() - rss0, "map": m.v.nbytes, "raw": raw, "wall_s": wall,
                  "n_ok": len(P.shots) if hasattr(P, "shots") else None}))
"""


def run(tree: Path, folder: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # cwd = the tree: ``python -c`` puts the working folder first on sys.path
    out = subprocess.run([sys.executable, "-c", CHILD, str(Path(folder).resolve())], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__)
        return 2
    folder, trees = argv[0], [Path(p) for p in argv[1:]] or [Path(__file__).resolve().parents[1]]
    print(f"folder {folder}")
    print(f"{'tree':40s} {'peak / map':>10s} {'held / map':>10s} {'RSS held / map':>14s} {'map MB':>8s} "
          f"{'raw MB':>8s} {'wall s':>7s}")
    for tree in trees:
        r = run(tree, folder)
        print(f"{str(tree):40s} {r['peak'] / r['map']:10.2f} {r['held'] / r['map']:10.2f} "
              f"{r['rss_held'] / r['map']:14.2f} {r['map'] / 1e6:8.1f} "
              f"{r['raw'] / 1e6:8.1f} {r['wall_s']:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
