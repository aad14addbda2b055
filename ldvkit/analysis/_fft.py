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
* transforms pyFFTW does not implement, and transform lengths with a prime factor above
  :data:`MAX_PRIME_FACTOR` (13, the largest of FFTW's hard-coded radices), return
  ``NotImplemented`` and fall back to scipy's own pocketfft. On such lengths FFTW's
  generic-radix path was 1.2-2.9x slower than pocketfft here (``benchmarks/bench_fft.py``;
  the simulator's 20 ms record has 20001 = 3 * 59 * 113 samples), while on 13-smooth
  lengths pyFFTW was 1.3-1.8x faster.

Results equal scipy's own to rounding (``tests/analysis/test_analysis_fft.py``).
"""
from __future__ import annotations

import contextlib
import inspect
import threading

import numpy as np

import scipy  # lazy: scipy.fft loads on first use (scipy's lazy submodules); pyFFTW is imported where it is used

__all__ = ["fft_backend", "release_plans", "uses_fftw", "PLANNER_EFFORTS", "CACHE_KEEPALIVE_S", "MAX_PRIME_FACTOR"]

#: FFTW planner flags accepted by :func:`fft_backend`.
PLANNER_EFFORTS = ("FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE")

#: Seconds an unused cached plan is kept (pyFFTW's default is 0.1 s).
CACHE_KEEPALIVE_S = 60.0

#: Lengths with a larger prime factor are left to scipy's pocketfft.
MAX_PRIME_FACTOR = 13

_lock = threading.Lock()


def _largest_prime_factor(n: int) -> int:
    n = int(n)
    if n < 2:
        return 1
    largest = 1
    for p in (2, 3, 5, 7, 11, 13):
        while n % p == 0:
            n //= p
            largest = p
    f = 17
    while f * f <= n:
        while n % f == 0:
            n //= f
            largest = f
        f += 2
    return max(largest, n) if n > 1 else largest


def uses_fftw(n: int) -> bool:
    """True when a transform of length ``n`` goes to pyFFTW inside :func:`fft_backend`.

    Parameters
    ----------
    n : int
        Transform length (samples).

    Examples
    --------
    >>> uses_fftw(20000), uses_fftw(20001)     # 2^5 5^4 ; 3 59 113
    (True, False)
    """
    return _largest_prime_factor(n) <= MAX_PRIME_FACTOR


_ONE_D = {"fft", "ifft", "rfft", "irfft", "hfft", "ihfft", "dct", "idct", "dst", "idst"}


def _lengths(method, args, kwargs):
    """Transform lengths of a scipy.fft call, or None when they cannot be read."""
    name = getattr(method, "__name__", "")
    try:
        bound = inspect.signature(method).bind(*args, **kwargs)
    except (TypeError, ValueError):
        return None
    a = bound.arguments
    x = a.get("x")
    shape = getattr(x, "shape", None)
    if shape is None:
        try:
            shape = np.shape(x)
        except Exception:  # noqa: BLE001 - any unreadable input: let scipy decide
            return None
    if name in _ONE_D:
        n = a.get("n")
        axis = a.get("axis", -1)
        if n is None:
            if not shape:
                return None
            m = shape[axis]
            n = 2 * (m - 1) if name in ("irfft", "hfft") else m
        return [n]
    s_ = a.get("s")
    axes = a.get("axes")
    if s_ is not None:
        return list(s_) if not isinstance(s_, int) else [s_]
    if not shape:
        return None
    if axes is None:
        axes = range(len(shape))
    elif isinstance(axes, int):
        axes = [axes]
    return [shape[ax] for ax in axes]


class _PyFFTWBackend:
    """A ``scipy.fft`` backend (uarray protocol) forwarding to pyFFTW with fixed effort/threads."""

    __ua_domain__ = "numpy.scipy.fft"

    def __init__(self, planner_effort: str, threads: int):
        self.planner_effort = planner_effort
        self.threads = threads

    def __ua_function__(self, method, args, kwargs):
        import pyfftw.interfaces.scipy_fft as _pyfftw_scipy_fft  # lazy: pyFFTW, already loaded by fft_backend
        fn = getattr(_pyfftw_scipy_fft, getattr(method, "__name__", ""), None)
        if fn is None or fn is method:
            return NotImplemented
        lengths = _lengths(method, args, kwargs)
        if lengths is None or not all(uses_fftw(n) for n in lengths):
            return NotImplemented                     # pocketfft is faster on these lengths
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
    import pyfftw.interfaces.cache  # lazy: pyFFTW (0.3-0.8 s: it imports dask.array) only when transforms run
    import pyfftw.interfaces.scipy_fft  # noqa: F401  # lazy: (the backend's functions)
    with _lock:
        if not pyfftw.interfaces.cache.is_enabled():
            pyfftw.interfaces.cache.enable()
        pyfftw.interfaces.cache.set_keepalive_time(CACHE_KEEPALIVE_S)
    with scipy.fft.set_backend(_PyFFTWBackend(planner_effort, threads)):
        yield


def release_plans() -> None:
    """Drop the cached FFTW plans, and the arrays they hold, now (the next :func:`fft_backend` starts afresh).

    Each cached plan keeps its own input and output arrays (pyFFTW's interface cache), as large as the
    transform it was made for: after a map-wide spectrum, one block's worth per block shape, for
    :data:`CACHE_KEEPALIVE_S` seconds. A caller that is done with transforms of those shapes (the report,
    after its spectra) releases them here instead of holding that memory. Not for use while another thread
    is running transforms inside :func:`fft_backend`.

    Examples
    --------
    >>> import numpy as np, scipy.fft
    >>> with fft_backend():
    ...     _ = scipy.fft.rfft(np.ones(64))
    >>> release_plans()
    >>> import pyfftw.interfaces.cache
    >>> pyfftw.interfaces.cache.is_enabled()
    False
    """
    import pyfftw.interfaces.cache      # lazy: see fft_backend
    with _lock:
        pyfftw.interfaces.cache.disable()        # removes every cached object; fft_backend enables it again
