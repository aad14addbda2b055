"""Result objects of the analysis read like the summary.json dicts: ``result["field"]``."""
from __future__ import annotations

from dataclasses import fields

__all__ = ["KeyAccess"]


class KeyAccess:
    """Mixin for dataclasses: ``result["name"]`` reads the field ``name``; ``keys()`` lists them."""

    def __getitem__(self, key):
        names = [f.name for f in fields(self)]
        if key in names:
            return getattr(self, key)
        raise KeyError(f"{key!r}; fields are {', '.join(names)}")

    def keys(self):
        return [f.name for f in fields(self)]
