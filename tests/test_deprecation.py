"""ldvkit._deprecation: every old spelling warns once per use, names the new one and the removal release."""
import warnings

import pytest

from ldvkit import _deprecation as D


def test_renamed_parameter_maps_the_old_keyword_and_warns():
    @D.renamed_parameter(window="n_particles")
    def f(x, *, n_particles=7):
        return x, n_particles

    assert f(1) == (1, 7)
    assert f(1, n_particles=9) == (1, 9)
    with pytest.deprecated_call(match=r"f\(window=\.\.\.\) is deprecated and will be removed in ldvkit "
                                      + D.REMOVAL.replace(".", r"\.") + r"; use .*f\(n_particles=\.\.\.\)"):
        assert f(1, window=9) == (1, 9)
    with pytest.raises(TypeError, match="both window="):
        f(1, window=9, n_particles=7)


def test_deprecated_attribute_reads_the_new_one():
    class C:
        new = 3.0
        old = D.deprecated_attribute("old", "new")

    with pytest.deprecated_call(match=r"C\.old is deprecated .* use C\.new"):
        assert C().old == 3.0


def test_module_getattr_serves_old_names_and_refuses_others():
    ga = D.module_getattr("m", {"OLD": ("m.NEW", lambda: 5)})
    with pytest.deprecated_call(match=r"m\.OLD is deprecated .* use m\.NEW"):
        assert ga("OLD") == 5
    with pytest.raises(AttributeError, match="has no attribute 'OTHER'"):
        ga("OTHER")


def test_the_warning_points_at_the_callers_line():
    @D.renamed_parameter(a="b")
    def g(*, b=0):
        return b

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        g(a=1)
    assert w[0].filename == __file__
