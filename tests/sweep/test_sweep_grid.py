"""ldvkit.sweep.grid: NAME=VALUES parsing, the product grid, and every refusal (before anything runs)."""
import math

import numpy as np
import pytest

import sim
from ldvkit.sweep import GridError, parse_grid, parse_values, resolve_points
from ldvkit.sweep.grid import product


def test_range_includes_both_ends():
    assert parse_values("0.2:1:5") == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0], abs=1e-15)
    assert parse_values("1:1:1") == [1.0]
    assert parse_values("3:1:3") == [3.0, 2.0, 1.0]          # descending is a valid range
    vals = parse_values("0.05:1:100")
    assert len(vals) == 100 and vals[0] == 0.05 and vals[-1] == 1.0


def test_comma_list_and_spaces():
    assert parse_values("0.94, 1.5,2") == [0.94, 1.5, 2.0]
    assert parse_values("7") == [7.0]
    assert parse_values("1e-3") == [1e-3]


@pytest.mark.parametrize("text, msg", [
    ("", "no values"),
    ("1:2", "a:b:n"),
    ("1:2:3:4", "a:b:n"),
    ("1:2:x", "not an integer"),
    ("1:2:0", "at least 1 point"),
    ("1:2:1", "one point cannot span"),
    ("a,b", "not a number"),
    ("1,,2", "empty item"),
    ("nan", "finite"),
    ("1,inf", "finite"),
])
def test_values_refused(text, msg):
    with pytest.raises(GridError, match=msg):
        parse_values(text, "mass_ratio")


def test_product_first_name_slowest():
    g = parse_grid(["mass_ratio=0.5,1", "v0=0.5:1.5:3"])
    pts = product(g)
    assert len(pts) == 6
    assert [p["mass_ratio"] for p in pts] == [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
    assert [p["v0"] for p in pts] == [0.5, 1.0, 1.5] * 2


@pytest.mark.parametrize("args, msg", [
    (["foo=1"], "unknown sweep parameter 'foo'"),
    (["mass_ratio"], "NAME=VALUES"),
    (["v0=1", "v0=2"], "given twice"),
])
def test_grid_refused(args, msg):
    with pytest.raises(GridError, match=msg):
        parse_grid(args)


def test_points_resolve_diameters_and_masses():
    pts = resolve_points({"mass_ratio": [0.24, 1.0], "striker_mass_ratio": [0.17, 2.0]}, case="AR2", n_beads=50,
                         energy_at=[10])
    assert len(pts) == 4 and [p.index for p in pts] == [0, 1, 2, 3]
    p = pts[1]                                                    # mass ratio 0.24, striker 2 M
    ch = p.chain()
    assert ch.n_beads == 50 and ch.wall_right and not ch.wall_left
    assert ch.masses[1] / ch.masses[0] == pytest.approx(0.24, rel=1e-12)
    assert ch.masses[2] == ch.masses[0]                           # heavy first, alternating
    st = p.striker().resolved(ch)
    assert st.mass / ch.masses[0] == pytest.approx(2.0, rel=1e-12)
    assert p.light_diameter_mm == pytest.approx(19.05 * 0.24 ** (1 / 3), rel=1e-12)
    # light_diameter_mm sets the mass ratio, the case its default
    q = resolve_points({"light_diameter_mm": [15.978]}, case="AR1", n_beads=50, energy_at=[10])[0]
    assert q.mass_ratio == pytest.approx((15.978 / 19.05) ** 3, rel=1e-12)
    r = resolve_points({}, case="R2", n_beads=50, energy_at=[10])
    assert len(r) == 1 and r[0].light_diameter_mm == 11.839 and r[0].v0 == 0.94 and r[0].damping == 0.0
    assert r[0].group_key() == resolve_points({"v0": [2.0]}, case="R2", n_beads=50, energy_at=[10])[0].group_key()


@pytest.mark.parametrize("grid, opts, msg", [
    ({"mass_ratio": [0.5, -0.1]}, {}, r"mass_ratio=-0.1 cannot be valid"),
    ({"mass_ratio": [0.0]}, {}, r"mass_ratio=0 cannot be valid"),
    ({"mass_ratio": [1.5]}, {}, r"light over heavy"),
    ({"light_diameter_mm": [25.0]}, {}, r"larger than the heavy bead"),
    ({"striker_mass_ratio": [-1.0]}, {}, r"striker_mass_ratio=-1"),
    ({"v0": [0.0]}, {}, r"v0=0 cannot be valid"),
    ({}, {"v0": -1.0}, r"v0=-1"),
    ({"damping": [-1.0]}, {}, r"damping=-1"),
    ({"n_beads": [100.5]}, {}, r"n_beads=100.5"),
    ({"n_beads": [0]}, {}, r"n_beads=0"),
    ({"mass_ratio": [0.5], "light_diameter_mm": [10.0]}, {}, r"both set the light bead"),
    ({"v0": [0.5, 1.0]}, {"damping": 2.0}, r"damped chain breaks"),
    ({"v0": [0.5, 1.0], "damping": [0.0, 2.0]}, {}, r"damped chain breaks"),
    ({"foo": [1.0]}, {}, r"unknown sweep parameter"),
    ({"mass_ratio": [0.5, 1.0, 0.5]}, {}, r"mass_ratio=0.5 is given twice"),
    ({"mass_ratio": []}, {}, r"no values"),
    ({}, {"case": "X9"}, r"Unknown case"),
    ({}, {"method": "euler"}, r"Unknown method"),
    ({"damping": [0.0, 1.0]}, {"method": "verlet"}, r"only implemented for method='rk4'"),
    ({}, {"t_end": -1e-3}, r"t_end"),
    ({}, {"energy_at": [2]}, r"E_lead_p2"),
    ({"n_beads": [300, 60]}, {"energy_at": [40, 80]}, r"E_lead_p80.*60 beads"),
    ({}, {"energy_at": [40.5]}, r"not an integer"),
])
def test_resolve_refusals(grid, opts, msg):
    kw = dict(n_beads=300, energy_at=[40])
    kw.update(opts)
    with pytest.raises(GridError, match=msg):
        resolve_points(grid, **kw)


def test_single_v0_with_damping_is_allowed():
    pts = resolve_points({"damping": [0.0, 5.0]}, v0=1.2, n_beads=50, energy_at=[10])
    assert [p.damping for p in pts] == [0.0, 5.0] and all(p.v0 == 1.2 for p in pts)


def test_strings_are_parsed_like_the_cli():
    a = resolve_points(["mass_ratio=0.2:1:3"], n_beads=50, energy_at=[10])
    b = resolve_points({"mass_ratio": list(np.linspace(0.2, 1, 3))}, n_beads=50, energy_at=[10])
    assert a == b
    assert all(math.isclose(p.light_diameter_mm, 19.05 * p.mass_ratio ** (1 / 3)) for p in a)
    np.testing.assert_allclose(a[0].chain().radii, sim.diatomic_chain(50, 9.525e-3, mass_ratio=0.2).radii,
                               rtol=1e-15)


@pytest.mark.parametrize("module", ["ldvkit.sweep.grid", "ldvkit.sweep.runner", "ldvkit.sweep.metrics",
                                    "ldvkit.sweep.outputs", "ldvkit.sweep.tasks", "ldvkit.sweep.executors",
                                    "ldvkit.sweep.book"])
def test_docstring_examples(module):
    import doctest
    import importlib
    res = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert res.failed == 0
