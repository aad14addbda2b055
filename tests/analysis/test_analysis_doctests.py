"""The numpydoc examples of ldvkit.analysis run and give what they show."""
import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["_fft", "_passage", "spectra", "energy", "waves"])
def test_docstring_examples(name):
    mod = importlib.import_module(f"ldvkit.analysis.{name}")
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
