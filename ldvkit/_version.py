"""The installed ldvkit version, in a leaf module every layer may import (it imports nothing of ldvkit)."""
try:
    from importlib.metadata import PackageNotFoundError, version as _version
    __version__ = _version("ldvkit")
except PackageNotFoundError:       # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
