"""Block-wise evaluation of map-sized computations (issue 9, scale): the one block size, and views.

The analyses of a :class:`~ldvkit.SurfaceMap` work through it in blocks (time columns, particle rows, one
repetition) so that their temporaries scale with a block, not with the map: a 300-particle x 40,000-sample
map of 3 repetitions is 0.29 GB of float64, and an expression such as ``np.where(np.isnan(v), -np.inf, v)``
on all of it costs as much again per temporary.
"""
from __future__ import annotations

import dataclasses

__all__ = ["BLOCK_VALUES", "block_length", "map_view"]

#: Values one block of a map-wide computation holds, at most: 2**19 float64 values, 4 MB per temporary array.
#: A block is a few hundred particles x ~1,700 time samples, or ~13 particles x 40,000 samples; each analysis
#: holds a handful of such temporaries at a time, a few tens of MB whatever the map's size. Results do not
#: depend on it (the tests compare block-wise and whole-array results).
BLOCK_VALUES = 1 << 19


def block_length(per_item: int, block_values: int | None = None) -> int:
    """Items (time samples, particles, frames) per block when each holds ``per_item`` values (at least 1).

    ``block_values`` defaults to :data:`BLOCK_VALUES`, read at each call.
    """
    n = BLOCK_VALUES if block_values is None else block_values
    return max(1, int(n) // max(1, int(per_item)))


def map_view(m, repetition=None, start=0, stop=None):
    """The map restricted to one repetition and the particles ``start:stop`` (positions), without copying.

    Unlike :meth:`~ldvkit.SurfaceMap.select` (which copies ``v`` with fancy indexing), every array is a
    slice (a view) of ``m``'s, so a block costs no memory of its own.

    Parameters
    ----------
    m : ldvkit.SurfaceMap
    repetition : int, optional
        Position (0-based) of the repetition to keep; default all.
    start, stop : int
        Positions of the first and one past the last particle kept.

    Returns
    -------
    ldvkit.SurfaceMap
    """
    stop = m.n_p if stop is None else stop
    rs = slice(None) if repetition is None else slice(repetition, repetition + 1)
    ps = slice(start, stop)
    bb = m.bead_beta
    bb = bb[start:max(start, stop - 1)] if bb is not None and bb.size == m.n_p - 1 else None   # as select()
    out = dataclasses.replace(m, particles=m.particles[ps], v=m.v[rs, ps], positions_m=m.positions_m[ps],
                              masses_kg=m.masses_kg[ps], heavy=m.heavy[ps],
                              striker_velocity_m_s=m.striker_velocity_m_s[rs, ps], bead_beta=bb,
                              repetitions=m.repetitions[rs], provenance=dict(m.provenance))
    if hasattr(m, "striker_beta"):                   # not a field: carried along when a map has one
        out.striker_beta = m.striker_beta
    return out
