"""The documentation site (docs/): its API reference lists the public API, its examples are what sphinx-gallery
runs, and the one documented build command is the one CI runs."""
import ast
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _listed():
    text = (DOCS / "api.rst").read_text(encoding="utf-8")
    out, module = set(), None
    for line in text.splitlines():
        m = re.match(r"\.\. currentmodule:: (\S+)", line)
        if m:
            module = m.group(1)
        elif module and re.match(r"   [A-Za-z_][\w]*$", line):
            out.add(f"{module}.{line.strip()}")
    return out


@pytest.mark.parametrize("module", ["ldvkit.analysis", "ldvkit.plot", "ldvkit.io", "sim"])
def test_api_reference_lists_every_public_function_and_class(module):
    import importlib
    mod = importlib.import_module(module)
    listed = _listed()
    public = [n for n in mod.__all__ if (inspect.isfunction(getattr(mod, n)) or inspect.isclass(getattr(mod, n)))
              and not n.startswith("_")]
    skip = {"ldvkit.plot.paper_style", "ldvkit.plot.surface_image", "ldvkit.plot.surface_percentile",
            "ldvkit.analysis.release_plans", "sim.warmup", "sim.HertzFactors"}
    missing = [f"{module}.{n}" for n in public if f"{module}.{n}" not in listed and f"{module}.{n}" not in skip]
    assert not missing, f"docs/api.rst does not list {missing}"
    for name in listed:
        if name.startswith(module + ".") and name.count(".") == module.count(".") + 1:
            assert hasattr(mod, name.rsplit(".", 1)[1]), f"docs/api.rst lists {name}, which does not exist"


def test_gallery_scripts_are_sphinx_gallery_examples():
    scripts = sorted((DOCS / "examples").glob("plot_*.py")) + sorted((DOCS / "tutorial").glob("plot_*.py"))
    assert len(scripts) >= 6
    for path in scripts:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        doc = ast.get_docstring(tree)
        assert doc, f"{path.name}: sphinx-gallery needs a docstring with a title"
        title, underline = doc.splitlines()[:2]
        assert underline == "=" * len(title), f"{path.name}: the title's underline must match it"
        assert "instrument_samples" not in path.read_text(), f"{path.name} reads files outside the repository"
    for folder in ("examples", "tutorial"):
        assert (DOCS / folder / "GALLERY_HEADER.rst").is_file()


def test_the_documented_build_is_the_one_ci_runs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -e ".[docs]"' in readme and "python -m sphinx -W docs docs/_build" in readme
    assert '.venv/bin/pip install -q -e ".[docs]"' in ci and "python -m sphinx -W -q docs docs/_build" in ci
    import tomllib
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for pkg in ("sphinx", "numpydoc", "pydata-sphinx-theme", "sphinx-gallery", "myst-parser"):
        assert any(d.startswith(pkg) for d in extras["docs"]), pkg
    assert {"xarray", "h5netcdf"} <= {re.split(r"[<>=]", d)[0] for d in extras["xarray"]}
    assert {"xarray", "h5netcdf"} <= {re.split(r"[<>=]", d)[0] for d in extras["test"]}
    conf = (DOCS / "conf.py").read_text()
    assert "DESIGN" in (DOCS / "index.rst").read_text() and (DOCS / "DESIGN.md").is_file() and "myst_parser" in conf
