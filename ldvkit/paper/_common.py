"""What the paper's tasks share: the paper's heavy bead and a context that silences NaN statistics."""
from __future__ import annotations

import contextlib
import warnings

import numpy as np

__all__ = ["HEAVY_RADIUS_M", "quiet", "first_time"]

#: Heavy bead radius of every chain of the paper, m.
HEAVY_RADIUS_M = 9.525e-3


@contextlib.contextmanager
def quiet():
    """Silence the RuntimeWarnings of NaN statistics (frames without a pulse, empty means) inside a task."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def first_time(centre, t, p):
    """First time (s) the leading-pulse window's centre reaches particle ``p`` (NaN if never)."""
    hit = np.flatnonzero(np.nan_to_num(np.asarray(centre, dtype=float), nan=-1) >= p)
    return float(t[hit[0]]) if hit.size else float("nan")
