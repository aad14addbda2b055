"""pyFFTW as scipy.fft backend vs scipy's own pocketfft, on the transforms the analysis runs.

Run: ``python benchmarks/bench_fft.py [--threads N] [--repeat R]``

Each case times ``scipy.fft.rfft`` on a map-sized array with scipy's default backend and
inside ``ldvkit.analysis.fft_backend`` (plans cached; planning done in a warm-up call outside
the timing, its MEASURE cost printed), for FFTW_ESTIMATE and FFTW_MEASURE plans, calls
interleaved, best of R, side by side with ratios (> 1: pyFFTW faster). Lengths with a prime
factor above 13 are routed to pocketfft by the backend; a raw pyFFTW plan on such a length
shows why. Last, ``frequency_spectrum`` end to end against ``scipy.signal.periodogram``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pyfftw.builders
import scipy.fft
import scipy.signal

from ldvkit.analysis import fft_backend, frequency_spectrum
from ldvkit.analysis._fft import uses_fftw

# (label, shape, axis): a simulated map (300 beads x 20 ms at 1 MHz, odd and even lengths),
# a measured map (34 particles x 2 ms), and the wavenumber transforms along the chain
CASES = [
    ("freq map sim 300x20001 (odd n)", (300, 20001), -1),
    ("freq map sim 300x20000", (300, 20000), -1),
    ("freq map sim 300x20480 (2^n*5)", (300, 20480), -1),
    ("freq map exp 34x2000", (34, 2000), -1),
    ("k map mixed 20001x300 (axis 0)", (300, 20001), 0),
    ("k map sub-lattice 20001x150", (20001, 150), -1),
    ("k map exp 2000x34", (2000, 34), -1),
]


def interleaved(fns, repeat):
    """Best-of-``repeat`` wall time of each callable, the calls interleaved so load drifts hit all alike."""
    ts = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            ts[k].append(time.perf_counter() - t0)
    return [min(t) for t in ts]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"threads={args.threads}, best of {args.repeat} interleaved runs; times in ms; ratio = scipy / pyFFTW")
    print(f"{'transform':34s} {'scipy':>9s} {'ESTIMATE':>9s} {'ratio':>6s} {'MEASURE':>9s} {'ratio':>6s} "
          f"{'plan(M)':>9s}  route")
    for label, shape, axis in CASES:
        x = rng.normal(size=shape)

        def run(effort):
            with fft_backend(planner_effort=effort, threads=args.threads):
                scipy.fft.rfft(x, axis=axis)

        run("FFTW_ESTIMATE")
        t0 = time.perf_counter()
        run("FFTW_MEASURE")                          # MEASURE planning, cached for the timed calls
        plan = time.perf_counter() - t0
        t = interleaved([lambda: scipy.fft.rfft(x, axis=axis), lambda: run("FFTW_ESTIMATE"),
                         lambda: run("FFTW_MEASURE")], args.repeat)
        route = "pyFFTW" if uses_fftw(shape[axis]) else "pocketfft (prime factor > 13)"
        print(f"{label:34s} {t[0] * 1e3:9.2f} {t[1] * 1e3:9.2f} {t[0] / t[1]:6.2f} {t[2] * 1e3:9.2f} "
              f"{t[0] / t[2]:6.2f} {plan * 1e3:9.1f}  {route}")
    # the raw FFTW path on an awkward length, to show why it is routed to pocketfft
    x = rng.normal(size=(300, 20001))
    plan = pyfftw.builders.rfft(np.empty_like(x), planner_effort="FFTW_ESTIMATE", threads=args.threads)
    t = interleaved([lambda: scipy.fft.rfft(x), lambda: plan(x)], args.repeat)
    print(f"{'raw FFTW plan, 300x20001':34s} {t[0] * 1e3:9.2f} {t[1] * 1e3:9.2f} {t[0] / t[1]:6.2f}"
          f"{'':27s}(pyfftw.builders, not used by ldvkit)")
    # end to end: the frequency map of a 300-bead, 20 ms simulation, and of a 20000-sample record
    for n in (20001, 20000):
        x = rng.normal(size=(300, n))
        frequency_spectrum(x, 1e6)
        t = interleaved([lambda: scipy.signal.periodogram(x, fs=1e6, window="hann", detrend=False),
                         lambda: frequency_spectrum(x, 1e6)], args.repeat)
        print(f"{f'periodogram 300x{n} end to end':34s} {t[0] * 1e3:9.2f} {t[1] * 1e3:9.2f} {t[0] / t[1]:6.2f}"
              f"{'':27s}(frequency_spectrum vs scipy.signal.periodogram)")


if __name__ == "__main__":
    main()
