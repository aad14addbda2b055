"""The one place deprecated spellings go through (a leaf module: it imports nothing of ldvkit).

Every renamed public name keeps its old spelling for a while; each use of the old spelling warns with a
:class:`DeprecationWarning` naming the new spelling and the release that removes the old one, as scipy does
(``scipy._lib.deprecation``). The pieces:

- :func:`warn_deprecated`: the warning itself (any other case);
- :func:`renamed_parameter`: a decorator that accepts a keyword argument's old name;
- :func:`deprecated_attribute`: a read-only property under an attribute's old name;
- :func:`module_getattr`: a module ``__getattr__`` for module-level names that were renamed or moved.

The test suite turns DeprecationWarnings into errors (``pyproject.toml``), so ldvkit's own code and tests
use the current names only; tests of an alias check its warning with ``pytest.deprecated_call``.

Examples
--------
>>> import warnings
>>> @renamed_parameter(window="n_particles")
... def energy(*, n_particles=7):
...     return n_particles
>>> with warnings.catch_warnings(record=True) as w:
...     warnings.simplefilter("always")
...     energy(window=9), str(w[0].message)
(9, 'energy(window=...) is deprecated and will be removed in ldvkit 0.3; use energy(n_particles=...)')
"""
from __future__ import annotations

import functools
import warnings

__all__ = ["REMOVAL", "warn_deprecated", "renamed_parameter", "deprecated_attribute", "module_getattr"]

#: The release that removes the spellings deprecated now.
REMOVAL = "0.3"


def warn_deprecated(old: str, new: str, *, removal: str = REMOVAL, stacklevel: int = 2) -> None:
    """Warn that ``old`` is deprecated in favour of ``new``.

    Parameters
    ----------
    old, new : str
        The old and the new spelling, as the user writes them (``"SurfaceMap.fs"``,
        ``"SurfaceMap.sample_rate"``).
    removal : str
        The ldvkit release that removes ``old``.
    stacklevel : int
        As :func:`warnings.warn`'s, counted from the caller of this function (2: its caller's caller).
    """
    warnings.warn(f"{old} is deprecated and will be removed in ldvkit {removal}; use {new}",
                  DeprecationWarning, stacklevel=stacklevel + 1)


def renamed_parameter(*, removal: str = REMOVAL, **renames: str):
    """Decorator: accept each keyword argument ``old`` of ``renames`` (``old="new"``) as ``new``, warning.

    Passing both spellings is a :class:`TypeError`.
    """
    def deco(func):
        name = func.__qualname__

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{name}() got both {old}= (deprecated) and {new}=; pass {new}= only")
                    warn_deprecated(f"{name}({old}=...)", f"{name}({new}=...)", removal=removal, stacklevel=2)
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)
        return wrapper
    return deco


def deprecated_attribute(old: str, new: str, *, removal: str = REMOVAL) -> property:
    """A read-only property ``old`` that warns and returns the attribute ``new``.

    Use in a class body: ``fs = deprecated_attribute("fs", "sample_rate")``.
    """
    def get(self):
        cls = type(self).__name__
        warn_deprecated(f"{cls}.{old}", f"{cls}.{new}", removal=removal)
        return getattr(self, new)
    get.__doc__ = f"Deprecated name of :attr:`{new}` (removed in ldvkit {removal})."
    return property(get)


def module_getattr(module: str, renames: dict, *, removal: str = REMOVAL):
    """A module-level ``__getattr__`` serving old names, each warning once per use.

    Parameters
    ----------
    module : str
        The module's ``__name__``.
    renames : dict
        ``{old name: (new spelling shown to the user, zero-argument function returning the value)}``.

    Examples
    --------
    ``__getattr__ = module_getattr(__name__, {"DEFAULT_WINDOW": ("ldvkit.align.LEGACY_WINDOW",
    lambda: LEGACY_WINDOW)})``
    """
    def __getattr__(name):
        if name in renames:
            new, value = renames[name]
            warn_deprecated(f"{module}.{name}", new, removal=removal)
            return value()
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    return __getattr__
