"""Import contracts (issue 13, section 4; issue 20, section 4) and the public names around them.

The contract is written once, in pyproject.toml ``[tool.importlinter]``: one layers contract for the whole
package, sim at the bottom; this test runs ``lint-imports`` on it (it sees function-level imports too) and checks
that every module and sub-package of ldvkit is named in a layer (a new package cannot grow outside it).
Besides: ``import ldvkit.report.build`` works in a fresh interpreter (the function ``ldvkit.report`` used to hide the package), the one public
name for "build a report" is ``ldvkit.build_report``, and the defaults sim keeps for itself agree with
:mod:`ldvkit.defaults`.
"""
import os
import pkgutil
import re
import shutil
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _lint_imports():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    if not Path(exe).exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    return exe


def test_import_contracts_hold():
    r = subprocess.run([_lint_imports(), str(ROOT / "pyproject.toml")], cwd=ROOT, env=_env(),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "BROKEN" not in r.stdout and " KEPT" in r.stdout


def _contracts():
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]["contracts"]


def test_one_layers_contract_names_every_module():
    """One layers contract, sim at the bottom, the command line at the top; every top-level module and
    sub-package of ldvkit (sweep/, paper/, fit/ included) is in one of its layers."""
    (contract,) = _contracts()
    assert contract["type"] == "layers"
    layers = [[m.strip().strip("()") for m in re.split(r"[|:]", layer)] for layer in contract["layers"]]
    assert layers[-1] == ["sim"] and "ldvkit.cli" in layers[1] and "ldvkit.commands" in layers[2]
    named = [m for layer in layers for m in layer]
    assert len(named) == len(set(named))
    children = {f"ldvkit.{m.name}" for m in pkgutil.iter_modules([str(ROOT / "ldvkit")])}
    assert {"ldvkit.sweep", "ldvkit.paper", "ldvkit.fit", "ldvkit.analysis"} <= children
    assert sorted(children - set(named)) == []
    assert not contract.get("ignore_imports")


def test_sim_imports_nothing_of_ldvkit():
    """Not even the package itself (``ldvkit/__init__`` is in no layer): sim stays a separate package."""
    grimp = pytest.importorskip("grimp", reason="import-linter is not installed (pip install -e '.[test]')")
    graph = grimp.build_graph("sim", "ldvkit", cache_dir=None)
    bad = sorted((m, i) for m in graph.find_descendants("sim") | {"sim"}
                 for i in graph.find_modules_directly_imported_by(m) if i.split(".")[0] == "ldvkit")
    assert bad == []


def test_a_broken_contract_is_reported(tmp_path):
    """The checker can fail: a contract that the code breaks (report imports io) is reported BROKEN."""
    cfg = tmp_path / "contracts.toml"
    cfg.write_text('[tool.importlinter]\nroot_packages = ["ldvkit"]\n\n'
                   '[[tool.importlinter.contracts]]\nname = "report never imports io (false on purpose)"\n'
                   'type = "forbidden"\nsource_modules = ["ldvkit.report"]\nforbidden_modules = ["ldvkit.io"]\n')
    r = subprocess.run([_lint_imports(), str(cfg)], cwd=ROOT, env=_env(), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode != 0 and "BROKEN" in r.stdout
    # a layers contract upside down (io above report, which reads folders through it) is broken too
    cfg.write_text('[tool.importlinter]\nroot_packages = ["ldvkit"]\n\n'
                   '[[tool.importlinter.contracts]]\nname = "io above report (false on purpose)"\n'
                   'type = "layers"\nlayers = ["ldvkit.io", "ldvkit.report"]\n')
    r = subprocess.run([_lint_imports(), str(cfg)], cwd=ROOT, env=_env(), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode != 0 and "BROKEN" in r.stdout
    assert "ldvkit.report is not allowed to import ldvkit.io" in r.stdout


def test_report_package_imports_in_a_fresh_interpreter():
    code = ("import ldvkit.report.build as b, ldvkit, types; "
            "assert isinstance(ldvkit.report, types.ModuleType) and ldvkit.report.build is b; "
            "assert ldvkit.build_report is b.build_report; "
            "import ldvkit.report.summary, ldvkit.report.quantities, ldvkit.report.tasks; print('ok')")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_calling_the_package_is_the_deprecated_spelling(tmp_path):
    import ldvkit
    with pytest.raises(OSError, match="does not exist"), pytest.warns(DeprecationWarning, match="build_report"):
        ldvkit.report(tmp_path / "nowhere", tmp_path / "out")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(OSError, match="does not exist"):
            ldvkit.build_report(tmp_path / "nowhere", tmp_path / "out")


def test_cli_start_loads_no_heavy_module():
    """`ldvkit --help` builds every sub-parser (reading their defaults) without numba, scipy or matplotlib."""
    code = ("import sys; from ldvkit.cli import build_parser; build_parser(); "
            "print(','.join(m for m in ('numba', 'scipy', 'matplotlib', 'h5py', 'pandas', 'sim') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""


def test_defaults_are_written_once():
    import sim
    from ldvkit import defaults
    from ldvkit.cli import build_parser
    from ldvkit.experiment import ChainSpec, LDVSpec, StrikerSpec, TriggerSpec, parse_experiment
    from ldvkit.synth import SynthConfig
    assert sim.Striker().velocity == defaults.V0_M_S                 # sim keeps its own copy: they agree
    assert sim.MATERIALS[defaults.MATERIAL] == sim.CHROME_STEEL
    exp = parse_experiment('[chain]\nmaterial = "chrome_steel"\nheavy_diameter_mm = 19.05\nn_beads = 3\n[striker]\ndiameter_mm = 19.05\n')
    assert exp.striker.velocity_m_s == StrikerSpec(19.05).velocity_m_s == defaults.V0_M_S
    assert exp.ldv == LDVSpec() and (exp.ldv.angle_deg, exp.ldv.scale_m_s_per_V, exp.ldv.channel) == (
        defaults.ANGLE_DEG, defaults.SCALE_M_S_PER_V, defaults.LDV_CHANNEL)
    assert exp.trigger == TriggerSpec() and exp.trigger.channel == defaults.TRIGGER_CHANNEL
    assert exp.chain.material == ChainSpec([19.05]).material == defaults.MATERIAL
    m = sim.CHROME_STEEL
    assert (exp.chain.E_Pa, exp.chain.nu, exp.chain.rho_kg_m3) == (m.E, m.nu, m.rho)
    cfg = SynthConfig()
    assert (cfg.v0_m_s, cfg.v0_std_m_s, cfg.angle_deg, cfg.scale_m_s_per_V) == (
        defaults.V0_M_S, defaults.V0_STD_M_S, defaults.ANGLE_DEG, defaults.SCALE_M_S_PER_V)
    p = build_parser()
    synth = p.parse_args(["synth", "-o", "x"])
    assert (synth.v0, synth.v0_std, synth.angle, synth.scale, synth.noise, synth.sample_rate) == (
        cfg.v0_m_s, cfg.v0_std_m_s, cfg.angle_deg, cfg.scale_m_s_per_V, cfg.ldv_noise, cfg.sample_rate_hz)
    assert p.parse_args(["simulate", "-o", "x.h5"]).v0 == defaults.V0_M_S
    assert p.parse_args(["report", "f", "-o", "x"]).dpi == defaults.DPI


def test_material_table_is_the_simulators():
    import sim
    from ldvkit import experiment
    with pytest.deprecated_call(match="sim.MATERIALS"):       # the former table: a deprecated view of sim's
        assert experiment.MATERIALS == {k: (m.E, m.nu, m.rho) for k, m in sim.MATERIALS.items()}
    assert {k: experiment.material_properties(k) for k in sim.MATERIALS} == \
        {k: (m.E, m.nu, m.rho) for k, m in sim.MATERIALS.items()}
    with pytest.raises(ValueError, match="unknown material 'brass'"):
        experiment.material_properties("brass")
