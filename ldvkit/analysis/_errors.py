"""The analysis' own exception (a leaf module: every analysis module imports it)."""
from __future__ import annotations

__all__ = ["AnalysisError"]


class AnalysisError(ValueError):
    """An analysis cannot be done on this map (too few or non-consecutive particles, no light
    sub-lattice, no pulse found, unknown E0, ...), as opposed to a bad argument.

    A subclass of :class:`ValueError`, so code that caught ``ValueError`` keeps working; the report
    catches this class only and turns it into a note (a bad argument or a bug still fails loudly).
    """
