"""Write tests/data/refactor_baseline.json.gz: what the issue-20 redesign must not change.

Made once, at commit d01db45 (before the redesign), with::

    for f in AR1 AR1_dissipative AR2 R1 R2; do ldvkit report sample_data/$f -o BASE/$f -q; done
    ldvkit paper --quick -o BASE/paper -q -j 2
    python tests/data/make_refactor_baseline.py BASE

It stores each folder's whole summary.json, less what says when, where and how fast it ran
(``provenance``, ``timings_s``, ``options.jobs``), and the quick paper's claims.json.
``tests/test_refactor_baseline.py`` compares a fresh run with it, leaf by leaf.
"""
import gzip
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _baseline import strip  # noqa: E402  (the one copy: the test strips a fresh summary the same way)

FOLDERS = ("AR1", "AR1_dissipative", "AR2", "R1", "R2")


def main(base):
    base = Path(base)
    data = {"commit": "d01db45", "folders": {}, "paper_quick": None}
    for name in FOLDERS:
        data["folders"][name] = strip(json.loads((base / name / "summary.json").read_text()))
    data["paper_quick"] = json.loads((base / "paper" / "claims.json").read_text())
    out = Path(__file__).with_name("refactor_baseline.json.gz")
    with gzip.open(out, "wt") as fh:
        json.dump(data, fh, separators=(",", ":"))
    print(out, out.stat().st_size, "bytes")


if __name__ == "__main__":
    main(sys.argv[1])
