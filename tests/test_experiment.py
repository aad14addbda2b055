"""experiment.toml: every error branch of the parser names the file, the key and what was expected;
defaults, foreign sections and the TOML round trip."""
import pytest

import sim
import ldvkit.experiment as E
from ldvkit import defaults
from ldvkit.experiment import ChainSpec, Experiment, parse_experiment, read_experiment

CHAIN = '[chain]\nmaterial = "chrome_steel"\nheavy_diameter_mm = 19.05\nlight_diameter_mm = 15.978\nn_beads = 4\n'
STRIKER = "[striker]\ndiameter_mm = 19.05\n"
GOOD = CHAIN + STRIKER


def _err(text, match):
    with pytest.raises(ValueError, match=match) as e:
        parse_experiment(text, source="exp.toml")
    assert str(e.value).startswith("exp.toml: ")
    return str(e.value)


@pytest.mark.parametrize("text, match", [
    ("[chain\n", "invalid TOML"),
    (GOOD + "speed = 3\n", r"\[striker\]\.speed|unknown key striker\.speed"),
    ("title = 'x'\n" + GOOD, "unknown top-level key 'title'"),
    ("chain = 3\n" + STRIKER, r"\[chain\] must be a table"),
    (GOOD + "[ldv]\ncolour = 'red'\n", "unknown key ldv.colour"),
    (GOOD + "[ldv]\nangle_deg = true\n", "ldv.angle_deg = True: expected a number or string, not a boolean"),
    (GOOD + "[ldv]\nchannel = 3.5\n", "ldv.channel = 3.5: expected str"),   # an int names the channel (issue 17)
    (GOOD.replace("n_beads = 4", 'n_beads = "4"'), "chain.n_beads = '4': expected int"),
    (STRIKER, r"missing required section \[chain\]"),
    (CHAIN, r"missing required section \[striker\]"),
    (GOOD.replace('"chrome_steel"', '"brass"'), "chain.material = 'brass': unknown; use one of"),
    (GOOD.replace('material = "chrome_steel"\n', 'material = "chrome_steel"\nE_Pa = 2e11\n'),
     "either chain.material or chain.E_Pa/nu/rho_kg_m3"),
    (GOOD.replace('material = "chrome_steel"\n', "E_Pa = 2e11\nnu = 0.3\n"), r"missing \['rho_kg_m3'\]"),
    (GOOD.replace('material = "chrome_steel"\n', "E_Pa = -2e11\nnu = 0.3\nrho_kg_m3 = 7800\n"),
     "chain.E_Pa = -200000000000.0: expected a positive finite number"),
    (GOOD.replace('material = "chrome_steel"\n', "E_Pa = 2e11\nnu = 0.7\nrho_kg_m3 = 7800\n"),
     r"chain.nu = 0.7: expected a Poisson ratio in \(-1, 0.5\)"),
    (GOOD.replace("n_beads = 4\n", "n_beads = 4\ndiameters_mm = [19.05]\n"), "either chain.diameters_mm or"),
    ('[chain]\nmaterial = "chrome_steel"\ndiameters_mm = []\n' + STRIKER, "chain.diameters_mm is empty"),
    ('[chain]\nmaterial = "chrome_steel"\ndiameters_mm = [19.05, -1.0]\n' + STRIKER,
     r"chain.diameters_mm\[1\] = -1.0: expected a positive finite number"),
    (GOOD.replace("heavy_diameter_mm = 19.05\n", ""), "missing chain.heavy_diameter_mm"),
    (GOOD.replace("n_beads = 4\n", ""), "missing chain.n_beads"),
    (GOOD.replace("n_beads = 4", "n_beads = 0"), "chain.n_beads = 0: expected at least 1"),
    (GOOD.replace("n_beads = 4\n", "n_beads = 4\nsensor_mass_g = 0\n"), "chain.sensor_mass_g = 0: expected a positive"),
    (CHAIN + "[striker]\nvelocity_m_s = 0.9\n", "missing striker.diameter_mm"),
    (GOOD + "velocity_m_s = -0.9\n", "striker.velocity_m_s = -0.9: expected a positive finite number"),
    (GOOD + "[ldv]\nscale_m_s_per_V = 0\n", "ldv.scale_m_s_per_V = 0: expected a positive finite number"),
    (GOOD + "[ldv]\nangle_deg = 90\n", "ldv.angle_deg = 90.0: expected 0 <= angle < 90 degrees"),
    (GOOD + "[ldv]\nangle_deg = -5\n", "ldv.angle_deg = -5.0: expected 0 <= angle < 90 degrees"),
    (GOOD + "[trigger]\npolarity = 2\n", "trigger.polarity = 2: expected 1 or -1"),
])
def test_every_error_names_file_key_and_expectation(text, match):
    _err(text, match)


def test_file_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_experiment(tmp_path / "experiment.toml")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(GOOD.encode() + b"# caf\xe9\n")
    with pytest.raises(ValueError, match=r"latin1.toml: not UTF-8 text \(byte \d+\)"):
        read_experiment(bad)
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert read_experiment(bom).chain.n_beads == 4


def test_defaults_foreign_sections_and_round_trip():
    exp = parse_experiment(GOOD + "[synth]\nseed = 3\nnote = 'kept'\n")
    assert exp.striker.velocity_m_s == defaults.V0_M_S
    assert (exp.ldv.angle_deg, exp.ldv.scale_m_s_per_V, exp.ldv.channel, exp.ldv.delay_s) == (
        defaults.ANGLE_DEG, defaults.SCALE_M_S_PER_V, defaults.LDV_CHANNEL, defaults.DELAY_S)
    assert (exp.trigger.channel, exp.trigger.polarity) == (defaults.TRIGGER_CHANNEL, defaults.TRIGGER_POLARITY)
    assert exp.chain.wall is defaults.WALL and exp.chain.diameters_mm == [19.05, 15.978, 19.05, 15.978]
    assert exp.extra == {"synth": {"seed": 3, "note": "kept"}}
    again = parse_experiment(exp.to_toml())
    assert again.chain == exp.chain and again.striker == exp.striker and again.extra == exp.extra
    own = parse_experiment(GOOD.replace('material = "chrome_steel"\n', "E_Pa = 2e11\nnu = 0.3\nrho_kg_m3 = 7800\n"))
    assert own.chain.material is None and parse_experiment(own.to_toml()).chain == own.chain


def test_chainspec_material_from_the_simulators_table():
    c = ChainSpec([19.05, 15.978])
    m = sim.MATERIALS[defaults.MATERIAL]
    assert (c.E_Pa, c.nu, c.rho_kg_m3) == (m.E, m.nu, m.rho)
    assert ChainSpec([19.05], E_Pa=1e11, material="chrome_steel").E_Pa == 1e11      # a given value wins
    with pytest.raises(ValueError, match="give material or all of E_Pa, nu, rho_kg_m3"):
        ChainSpec([19.05], material=None)
    with pytest.raises(ValueError, match="unknown material 'unobtainium'"):
        ChainSpec([19.05], material="unobtainium")
    exp = Experiment(c, parse_experiment(GOOD).striker)
    assert exp.E0_J == pytest.approx(0.5 * exp.striker_mass_kg * defaults.V0_M_S ** 2)


def test_the_former_materials_table_and_from_toml_warn(tmp_path):
    with pytest.deprecated_call(match=r"ldvkit\.experiment\.MATERIALS is deprecated .* sim\.MATERIALS"):
        table = E.MATERIALS
    m = sim.MATERIALS["chrome_steel"]
    assert table["chrome_steel"] == (m.E, m.nu, m.rho)
    path = tmp_path / "experiment.toml"
    path.write_text(GOOD)
    with pytest.deprecated_call(match=r"Experiment\.from_toml\(path\) is deprecated .*read_experiment"):
        assert Experiment.from_toml(path) == read_experiment(path)
