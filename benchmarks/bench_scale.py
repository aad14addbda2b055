"""How ``ldvkit report`` scales with the size of a shot folder (issue 9, "Scale").

For each size, ``ldvkit synth`` writes an R2 folder (``--beads N --repetitions 3 --sample-rate 5e6``,
record length set by ``--post-trigger``) to a temporary folder (nothing large is kept), then a fresh
child process runs ``ldvkit.build_report`` on it and reports its wall time and its peak resident
memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of that child, workers included via
``RUSAGE_CHILDREN``). Printed side by side: total samples (beads x repetitions x samples per record,
per channel), wall time, time per million samples, peak RSS, and the target memory bound
``2 x (stitched map, float64) + 0.6 GB``.

Targets: time per sample flat within 1.5x from the smallest to the largest size; peak RSS within the
bound at every size.

    python benchmarks/bench_scale.py [--sizes S M L XL] [--jobs 1] [--no-compare-sim] [--keep DIR] [--stages]

Sizes (5 MHz, 3 repetitions; 16x in total samples from S to XL):
  S  75 beads x 10,000 samples (2 ms)     M  150 beads x 20,000 (4 ms)
  L  300 beads x 20,000 (4 ms)            XL 300 beads x 40,000 (8 ms)
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FS = 5e6
PRE = 0.2e-3
REPS = 3
SIZES = {"S": (75, 10_000), "M": (150, 20_000), "L": (300, 20_000), "XL": (300, 40_000)}

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import ldvkit
stages = []
if len(sys.argv) > 5 and sys.argv[5] == "1" and sys.platform.startswith("linux"):
    # peak RSS of each stage: VmHWM reset (/proc/self/clear_refs) before it, read after it
    from ldvkit.report import build as B
    sys.path.insert(0, sys.argv[6])
    import _procmem as pm
    def _wrap(mod, name, label):
        fn = getattr(mod, name)
        def w(*a, **k):
            before = pm.rss()
            pm.reset_peak()
            out = fn(*a, **k)
            stages.append((label, before, pm.peak(), pm.rss()))
            return out
        setattr(mod, name, w)
    for mod, name, label in ((B.io, "read_folder", "read"), (B.align, "process", "align"),
                             (B._stitch, "stitch", "stitch"), (B, "compute_quantities", "analysis"),
                             (B, "sim_on_grid", "sim on grid"), (B._figs, "render_all", "figures"),
                             (B.hdf5, "save_map", "save map"), (B, "render_page", "page")):
        _wrap(mod, name, label)
s = ldvkit.build_report(sys.argv[1], sys.argv[2], jobs=int(sys.argv[3]), progress=False,
                        compare_sim=sys.argv[4] == "1")
wall = time.perf_counter() - t0
self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
kids_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({"wall_s": wall, "self_kb": self_kb, "children_kb": kids_kb, "n_ok": s["n_ok"],
                  "n_shots": s["n_shots"], "timings_s": s["timings_s"], "n_t": len(s["energy"]["t_s"]),
                  "n_rep": len(s["repetitions"]), "particles": s["particles"],
                  "window": s["time_window_s"], "stages": stages}))
"""


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def synth(folder: Path, beads: int, n_samples: int) -> float:
    post = n_samples / FS - PRE
    cmd = [sys.executable, "-m", "ldvkit", "synth", "--case", "R2", "--beads", str(beads), "--repetitions",
           str(REPS), "--sample-rate", str(FS), "--pre-trigger", str(PRE), "--post-trigger", repr(post),
           "--seed", "1", "--digits", "6", "-q", "-o", str(folder)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=_env(), cwd=ROOT)
    return time.perf_counter() - t


def report(folder: Path, out: Path, jobs: int, compare_sim: bool, stages: bool = False) -> dict:
    r = subprocess.run([sys.executable, "-c", CHILD, str(folder), str(out), str(jobs), "1" if compare_sim else "0",
                        "1" if stages else "0", str(Path(__file__).resolve().parent)],
                       check=True, env=_env(), cwd=ROOT, capture_output=True, text=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    ap.add_argument("--jobs", type=int, default=1, help="report worker processes (default 1: one process)")
    ap.add_argument("--no-compare-sim", dest="compare_sim", action="store_false")
    ap.add_argument("--keep", type=Path, default=None, help="write the folders here instead of a temporary folder")
    ap.add_argument("--stages", action="store_true",
                    help="also print each stage's RSS before, peak and after (Linux: /proc/self VmHWM reset)")
    args = ap.parse_args(argv)
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="ldvkit_bench_scale_"))
    tmp.mkdir(parents=True, exist_ok=True)
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; R2, {REPS} repetitions, "
          f"{FS / 1e6:g} MHz; report with jobs={args.jobs}, compare_sim={args.compare_sim}")
    rows = []
    try:
        for name in args.sizes:
            beads, n = SIZES[name]
            folder = tmp / f"{name}_in"
            if not (folder / "shots.csv").exists():
                t_syn = synth(folder, beads, n)
                print(f"  {name}: synth {beads} beads x {REPS} x {n} samples in {t_syn:.1f} s", flush=True)
            res = report(folder, tmp / f"{name}_out", args.jobs, args.compare_sim, args.stages)
            total = beads * REPS * n
            n_p = res["particles"][-1] - res["particles"][0] + 1 if res["particles"] else 0
            map_bytes = res["n_rep"] * n_p * res["n_t"] * 8
            peak = max(res["self_kb"], res["children_kb"]) * 1024
            if res.get("stages"):     # resetting VmHWM resets ru_maxrss too: the stages' peaks count
                peak = max([peak] + [pk for _, _, pk, _ in res["stages"]])
            bound = 2 * map_bytes + 0.6e9
            rows.append((name, beads, n, total, res, map_bytes, peak, bound))
            tm = {k: v for k, v in res["timings_s"].items() if k != "total_s"}
            print(f"  {name}: {res['n_ok']}/{res['n_shots']} ok, wall {res['wall_s']:.1f} s; stages "
                  + ", ".join(f"{k[:-2]} {v:.1f}" for k, v in tm.items()), flush=True)
            if res.get("stages"):
                print(f"  {name}: RSS GB before / peak / after each stage (main process): "
                      + "; ".join(f"{lab} {b / 1e9:.2f}/{pk / 1e9:.2f}/{a / 1e9:.2f}" for lab, b, pk, a in res["stages"]),
                      flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
    print()
    print(f"{'size':4s} {'beads x reps x samples':>24s} {'Msamples':>9s} {'wall s':>8s} {'s/Msample':>10s} "
          f"{'peak RSS GB':>12s} {'map GB':>7s} {'bound GB':>9s} {'RSS/bound':>10s}")
    for name, beads, n, total, res, map_bytes, peak, bound in rows:
        print(f"{name:4s} {f'{beads} x {REPS} x {n}':>24s} {total / 1e6:9.2f} {res['wall_s']:8.1f} "
              f"{res['wall_s'] / (total / 1e6):10.3f} {peak / 1e9:12.2f} {map_bytes / 1e9:7.3f} {bound / 1e9:9.2f} "
              f"{peak / bound:10.2f}")
    if len(rows) >= 2:
        per = [r[4]["wall_s"] / (r[3] / 1e6) for r in rows]
        print(f"time per sample, largest / smallest: {per[-1] / per[0]:.2f}x (target <= 1.5x); "
              f"samples span {rows[-1][3] / rows[0][3]:.0f}x")
        print("memory within the bound at every size: " + ("yes" if all(r[6] <= r[7] for r in rows) else "NO"))
    print(f"load average {os.getloadavg()[0]:.2f} at end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
