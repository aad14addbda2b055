"""Shared test fixtures, the hypothesis profile of CI runs, and the numba cache filled in the background."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

# CI (CI=true, as .ci/run is run) replays the same examples on every run, so a red CI always means a change in the
# code, never a new random draw; local runs keep exploring new examples (and keep the failures they find in
# .hypothesis/). Tests' own @settings (max_examples, deadline) still apply.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT.parent / "shared" / "instrument_samples"

_prewarm = None


def pytest_sessionstart(session):
    """Fill the numba cache with every sim kernel (``sim.warmup(drag=True)``) in a second, niced process.

    On a cold cache (a fresh clone: CI, a newcomer's first run) compiling sim's kernels costs 3.5-4.5 min CPU, each
    dissipative law with and without drag 10-16 s, on the one core the suite runs on; the second core is idle for most
    of the suite, so the kernels compile there while the first tests run. It changes no result: a test that needs a
    kernel the background has not written yet compiles it itself, as it would without this, and numba writes its
    cache files atomically. On a warm cache the process only loads it (~2 s). ``LDVKIT_TEST_PREWARM=0`` turns it off.
    """
    global _prewarm
    if os.environ.get("LDVKIT_TEST_PREWARM", "1") == "0" or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return
    code = "import os; hasattr(os, 'nice') and os.nice(10); import sim; sim.warmup(drag=True)"
    _prewarm = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def pytest_sessionfinish(session, exitstatus):
    """Stop the background warm-up if the session ended first (a short run): no process outlives the suite."""
    if _prewarm is not None and _prewarm.poll() is None:
        _prewarm.terminate()
        try:
            _prewarm.wait(10)
        except subprocess.TimeoutExpired:
            _prewarm.kill()


@pytest.fixture
def instrument_samples() -> Path:
    """The real instrument exports in ../shared/instrument_samples (skips when absent)."""
    if not SAMPLES.is_dir():
        pytest.skip(f"real instrument samples not found at {SAMPLES}")
    return SAMPLES
