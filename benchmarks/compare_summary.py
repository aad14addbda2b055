"""Compare the numbers of two summary.json files (or two folders of them), ignoring timings and versions.

Usage: python benchmarks/compare_summary.py BASE NEW [--rtol 1e-9] [--atol 1e-12]
BASE/NEW: summary.json files, or report output folders, or a folder of such folders (matched by name).
Prints every differing path; exits 1 when any differs.  Used to check that a refactor keeps the
report's numbers (issue 13: "the report on each sample_data folder writes the same summary.json numbers").
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

SKIP = {"timings_s", "ldvkit_version", "created_utc", "command", "source_folder"}


def diff(a, b, path="", *, rtol, atol, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in SKIP:
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'new' if k in b else 'base'}")
                continue
            diff(a[k], b[k], f"{path}/{k}", rtol=rtol, atol=atol, out=out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} -> {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, f"{path}[{i}]", rtol=rtol, atol=atol, out=out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not math.isclose(a, b, rel_tol=rtol, abs_tol=atol):
            out.append(f"{path}: {a!r} -> {b!r}")
    elif a != b:
        out.append(f"{path}: {a!r} -> {b!r}")


def _files(p: Path):
    if p.is_file():
        return {"": p}
    if (p / "summary.json").is_file():
        return {"": p / "summary.json"}
    return {d.name: d / "summary.json" for d in sorted(p.iterdir()) if (d / "summary.json").is_file()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=1e-12)
    a = ap.parse_args(argv)
    fb, fn = _files(a.base), _files(a.new)
    bad = 0
    for name in sorted(set(fb) | set(fn)):
        if name not in fb or name not in fn:
            print(f"{name}: only in {'new' if name in fn else 'base'}")
            bad += 1
            continue
        out = []
        diff(json.loads(fb[name].read_text()), json.loads(fn[name].read_text()), rtol=a.rtol, atol=a.atol, out=out)
        print(f"{name or fb[name]}: {'same numbers' if not out else f'{len(out)} differences'}")
        for line in out[:40]:
            print("   ", line)
        bad += bool(out)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
