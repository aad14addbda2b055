"""Benchmark: memory held and peak while aligning and stitching one folder, two code trees side by side.

    python benchmarks/bench_align_memory.py FOLDER [TREE ...]

Each TREE (a checkout of ldvkit; default: this one) runs in its own child process: the folder is read
(``io.read_folder``, not counted), then ``align.process`` + ``stitch.stitch`` run under ``tracemalloc``
(numpy registers its buffers there).  Printed per tree: the peak traced memory during align + stitch,
what the Processed and the map still hold afterwards, both in units of the stitched map's float64 size,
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
tracemalloc.start()
t0 = time.perf_counter()
P = align.process(ss)
m = stitch.stitch(P)
wall = time.perf_counter() - t0
held, peak = tracemalloc.get_traced_memory()
print(json.dumps({"peak": peak, "held": held, "map": m.v.nbytes, "raw": raw, "wall_s": wall,
                  "n_ok": len(P.shots) if hasattr(P, "shots") else None}))
"""


def run(tree: Path, folder: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, folder], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__)
        return 2
    folder, trees = argv[0], [Path(p) for p in argv[1:]] or [Path(__file__).resolve().parents[1]]
    print(f"folder {folder}")
    print(f"{'tree':40s} {'peak / map':>10s} {'held / map':>10s} {'map MB':>8s} {'raw MB':>8s} {'wall s':>7s}")
    for tree in trees:
        r = run(tree, folder)
        print(f"{str(tree):40s} {r['peak'] / r['map']:10.2f} {r['held'] / r['map']:10.2f} {r['map'] / 1e6:8.1f} "
              f"{r['raw'] / 1e6:8.1f} {r['wall_s']:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
