"""Shared test fixtures, and the hypothesis profile of CI runs."""
import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI (CI=true, as .ci/run is run) replays the same examples on every run, so a red CI always means a change in the
# code, never a new random draw; local runs keep exploring new examples (and keep the failures they find in
# .hypothesis/). Tests' own @settings (max_examples, deadline) still apply.
settings.register_profile("ci", derandomize=True, database=None)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")

SAMPLES = Path(__file__).resolve().parents[1].parent / "shared" / "instrument_samples"


@pytest.fixture
def instrument_samples() -> Path:
    """The real instrument exports in ../shared/instrument_samples (skips when absent)."""
    if not SAMPLES.is_dir():
        pytest.skip(f"real instrument samples not found at {SAMPLES}")
    return SAMPLES
