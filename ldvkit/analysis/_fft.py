"""The one place pyFFTW enters ldvkit: a scoped ``scipy.fft`` backend with cached FFTW plans.

Library code calls :mod:`scipy.fft` (directly or through :mod:`scipy.signal`); the analysis
functions run those calls inside :func:`fft_backend`, which installs pyFFTW's
``scipy.fft`` interface as the backend for the duration of a ``with`` block only
(``scipy.fft.set_backend``; nothing is replaced globally). Inside the block:

* plans are kept in pyFFTW's interface cache (``pyfftw.interfaces.cache``), so a transform
  of a given shape, dtype and axis is planned once and reused by later calls (the cache
  keep-alive is raised from pyFFTW's 0.1 s to :data:`CACHE_KEEPALIVE_S`);
* the planner effort and the thread count are passed explicitly on every call
  (defaults ``"FFTW_ESTIMATE"`` and 1 thread: safe inside process pools, where pyFFTW
  threads must not be used);
* transforms pyFFTW does not implement return ``NotImplemented`` and fall back to
  scipy's own pocketfft.

Results equal scipy's own to rounding (``tests/test_analysis_fft.py``).
"""
from __future__ import annotations

import contextlib
import threading

import pyfftw
import pyfftw.interfaces.cache
import pyfftw.interfaces.scipy_fft as _pyfftw_scipy_fft
import scipy.fft

__all__ = ["fft_backend", "PLANNER_EFFORTS", "CACHE_KEEPALIVE_S"]

#: FFTW planner flags accepted by :func:`fft_backend`.
PLANNER_EFFORTS = ("FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE")

#: Seconds an unused cached plan is kept (pyFFTW's default is 0.1 s).
CACHE_KEEPALIVE_S = 60.0

_lock = threading.Lock()


class _PyFFTWBackend:
    """A ``scipy.fft`` backend (uarray protocol) forwarding to pyFFTW with fixed effort/threads."""

    __ua_domain__ = "numpy.scipy.fft"

    def __init__(self, planner_effort: str, threads: int):
        self.planner_effort = planner_effort
        self.threads = threads

    def __ua_function__(self, method, args, kwargs):
        fn = getattr(_pyfftw_scipy_fft, getattr(method, "__name__", ""), None)
        if fn is None or fn is method:
            return NotImplemented
        kwargs = dict(kwargs)
        if "planner_effort" in _signature_names(fn):
            kwargs.setdefault("planner_effort", self.planner_effort)
        if kwargs.get("workers") is None and "workers" in _signature_names(fn):
            kwargs["workers"] = self.threads
        return fn(*args, **kwargs)


_SIG_CACHE: dict = {}


def _signature_names(fn) -> frozenset:
    names = _SIG_CACHE.get(fn)
    if names is None:
        import inspect
        try:
            params = inspect.signature(fn).parameters.values()
        except (TypeError, ValueError):
            params = ()
        names = frozenset(p.name for p in params)
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            names |= {"planner_effort", "workers"}      # a wrapper taking **kwargs gets them too
        _SIG_CACHE[fn] = names
    return names


@contextlib.contextmanager
def fft_backend(*, planner_effort: str = "FFTW_ESTIMATE", threads: int = 1):
    """Run ``scipy.fft`` calls in the block through pyFFTW, with plans cached.

    Parameters
    ----------
    planner_effort : {"FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE"}
        FFTW planner flag for new plans. ``FFTW_MEASURE`` and above time candidate
        algorithms once per shape (seconds for awkward sizes) and then reuse the plan.
    threads : int
        FFTW threads per transform (>= 1). Keep 1 inside process pools.

    Yields
    ------
    None

    Raises
    ------
    ValueError
        For an unknown planner effort or a thread count below 1.

    Examples
    --------
    >>> import numpy as np, scipy.fft
    >>> x = np.random.default_rng(0).normal(size=1000)
    >>> with fft_backend():
    ...     X = scipy.fft.rfft(x)
    >>> bool(np.allclose(X, np.fft.rfft(x)))
    True
    """
    if planner_effort not in PLANNER_EFFORTS:
        raise ValueError(f"Unknown planner_effort: {planner_effort!r}; use one of {', '.join(PLANNER_EFFORTS)}")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads={threads!r}; need an integer >= 1")
    with _lock:
        if not pyfftw.interfaces.cache.is_enabled():
            pyfftw.interfaces.cache.enable()
        pyfftw.interfaces.cache.set_keepalive_time(CACHE_KEEPALIVE_S)
    with scipy.fft.set_backend(_PyFFTWBackend(planner_effort, threads)):
        yield
