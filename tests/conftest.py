"""Shared test fixtures."""
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1].parent / "shared" / "instrument_samples"


@pytest.fixture
def instrument_samples() -> Path:
    """The real instrument exports in ../shared/instrument_samples (skips when absent)."""
    if not SAMPLES.is_dir():
        pytest.skip(f"real instrument samples not found at {SAMPLES}")
    return SAMPLES
