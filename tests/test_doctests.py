"""The numpydoc examples of every module that has them run in the suite and give what they show
(issue 13: the doctests of align, stitch and sim ran nowhere; ``test_analysis_doctests.py`` keeps the
four analysis modules').  A module listed here without any example fails, so the list stays honest."""
import doctest
import importlib

import pytest

MODULES = [
    "sim.scaling", "sim.chain", "sim.simulate", "sim.dissipation",
    "ldvkit.stitch", "ldvkit.align.bandlimited", "ldvkit.align.impact", "ldvkit.align.convert",
    "ldvkit.records", "ldvkit._stats", "ldvkit.plot", "ldvkit.shot",
]


def _has_examples(mod):
    return any(t.examples for t in doctest.DocTestFinder().find(mod))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    assert _has_examples(mod), f"{name} lists no docstring examples any more: remove it here"
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0
