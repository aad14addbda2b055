"""The real instrument exports, for the reader tests (skipped where ../shared/instrument_samples is absent)."""
import pytest

from _io_helpers import SAMPLES


@pytest.fixture
def samples():
    d = SAMPLES.resolve()
    if not d.is_dir():
        pytest.skip("../shared/instrument_samples not present")
    return d
