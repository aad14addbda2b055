"""Leaf-by-leaf comparison with tests/data/refactor_baseline.json.gz (see make_refactor_baseline.py there).

The issue-20 redesign moves code and must not change a number, except the one quantity whose two
definitions became one (the pulse speed: see README, "Which pulse speed"). ``compare`` walks two JSON
trees and lists every leaf that differs: a number beyond ``rtol`` (relative, 1e-9 by default: the same
arithmetic in another order), a string, a boolean, a length, a key. Paths listed in ``allowed`` (their
prefixes, as ``"speed_force_one_sixth/value"``) may differ.

Two kinds of leaf pass within an absolute floor (``FLOORS``), because another CPU's rounding (its BLAS and vector
kernels; seen between an AVX2 and an AVX-512 machine, no code changed) moves them by more than 1e-9 of themselves:
a lag or offset in samples (a key ending ``_samples``) within 1e-6 sample: they come out of a Gauss-Newton fit that
stops at a 1e-4-sample step, and a lag near zero (1e-4 sample) moved by 3e-9 sample (3e-5 relative; 2e4 times below
the alignment's 0.02-sample accuracy); the spread of the normalised energies (``energy/std``, E/E0 ~ 1) within 1e-12:
the std of two energies that agree to 2e-5 loses five digits to cancellation, so the energies' 1e-13 moved it by
4e-9 of itself.
"""
import fnmatch
import gzip
import json
import math
from pathlib import Path

#: (pattern of a leaf's path less its list indices, absolute floor): see the module docstring
FLOORS = (("*_samples", 1e-6), ("energy/std", 1e-12))
BASELINE = Path(__file__).resolve().parent / "data" / "refactor_baseline.json.gz"


def load():
    with gzip.open(BASELINE, "rt") as fh:
        return json.load(fh)


def compare(got, want, *, rtol=1e-9, atol=1e-15, allowed=(), path=""):
    """Return a list of ``"path: got != want"`` strings (empty when the trees agree)."""
    if any(path == a or path.startswith(a + "/") for a in allowed):
        return []
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return [f"{path}: {type(got).__name__} != dict"]
        out = [f"{path}/{k}: missing" for k in want if k not in got]
        out += [f"{path}/{k}: new key" for k in got if k not in want]
        for k in want:
            if k in got:
                out += compare(got[k], want[k], rtol=rtol, atol=atol, allowed=allowed, path=f"{path}/{k}".lstrip("/"))
        return out
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{path}: length {len(got) if isinstance(got, list) else got!r} != {len(want)}"]
        out = []
        for i, (g, w) in enumerate(zip(got, want)):
            out += compare(g, w, rtol=rtol, atol=atol, allowed=allowed, path=f"{path}/{i}")
            if len(out) > 20:
                break
        return out
    if isinstance(want, bool) or want is None or isinstance(want, str):
        same = got == want and type(got) is type(want)
        return [] if same else [f"{path}: {got!r} != {want!r}"]
    if isinstance(got, bool) or not isinstance(got, (int, float)):
        return [f"{path}: {got!r} != {want!r}"]
    if math.isnan(want):
        return [] if math.isnan(got) else [f"{path}: {got!r} != nan"]
    floor = max([atol] + [f for pat, f in FLOORS if fnmatch.fnmatchcase(_key(path), pat)])
    return [] if abs(got - want) <= floor + rtol * abs(want) else [f"{path}: {got!r} != {want!r}"]


def _key(path):
    """A leaf's path less its list indices (``shots/108/xcorr_lag_samples`` -> ``shots/xcorr_lag_samples``)."""
    return "/".join(p for p in path.split("/") if not p.isdigit())


def strip(summary):
    """summary.json less what says when, where and how fast it ran (as the baseline was stored)."""
    summary = dict(summary)
    for key in ("provenance", "timings_s", "ldvkit_version"):
        summary.pop(key, None)
    summary["options"] = {k: v for k, v in summary["options"].items() if k != "jobs"}
    return summary
