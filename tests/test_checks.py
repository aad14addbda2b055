"""The report's physics checks (ldvkit.report.checks): every way a lab gets a folder wrong gives an
error-severity check naming the key to fix, and good folders give no error or warning.

The folders are small synthetic runs (R1, particles 1-14, 2 repetitions, Keysight CSV exports), changed the
way labs get things wrong; ``ldvkit.check_folder`` runs the report's stages without figures.
"""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ldvkit
from ldvkit import defaults, synth
from ldvkit.experiment import parse_experiment
from ldvkit.report.checks import CODES, run_checks

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("checks") / "r1"
    synth.make_folder("R1", d, repetitions=2, particles=list(range(1, 15)), seed=5, format="keysight")
    return d


def _variant(src, dst, toml=None, manifest=None):
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    if toml is not None:
        t = (dst / "experiment.toml").read_text()
        (dst / "experiment.toml").write_text(toml(t))
    if manifest is not None:
        lines = (dst / "shots.csv").read_text().splitlines()
        (dst / "shots.csv").write_text("\n".join([lines[0]] + [manifest(line.split(",")) for line in lines[1:]]) + "\n")
    return dst


def _sub(pattern, repl):
    return lambda t: re.sub(pattern, repl, t, flags=re.M)


def _scale_numbers(key_re, factor):
    """A toml edit multiplying every number assigned to a key matching key_re."""
    return lambda t: re.sub(rf"^({key_re}) = ([-0-9.e+]+)$", lambda m: f"{m[1]} = {float(m[2]) * factor!r}", t,
                            flags=re.M)


def _v0_times(factor):
    return lambda c: ",".join(c[:3] + [repr(float(c[3]) * factor)])


def _swap_channels(t):
    return t.replace('channel = "1"', 'channel = "@"').replace('channel = "2"', 'channel = "1"') \
        .replace('channel = "@"', 'channel = "2"')


# (name, toml edit, manifest edit, expected code, a key it must name, a word the message must hold)
MISTAKES = [
    ("scale in mm/s per V", _sub(r"^scale_m_s_per_V = .*$", "scale_m_s_per_V = 125.0"), None,
     "first_bead_velocity", "ldv.scale_m_s_per_V", "scale_m_s_per_V"),
    ("v0 in mm/s in the manifest", None, _v0_times(1000.0), "v0_implausible", "shots.csv:striker_velocity_m_s",
     "striker_velocity_m_s"),
    ("angle in radians", _sub(r"^angle_deg = .*$", "angle_deg = 0.785"), None, "first_bead_velocity",
     "ldv.angle_deg", "angle_deg"),
    ("diameters in metres", _scale_numbers(r"\w*diameter_mm", 1e-3), None, "speed_vs_model",
     "chain.heavy_diameter_mm", "diameters"),
    ("particle numbers shifted by one", None, lambda c: ",".join([c[0], str(int(c[1]) + 1)] + c[2:]),
     "particle_offset", "shots.csv:particle", "particle"),
    ("LDV and trigger channels swapped", _swap_channels, None, "channels_swapped", "trigger.channel", "swapped"),
]


@pytest.mark.parametrize("name, toml, manifest, code, key, word", MISTAKES, ids=[m[0] for m in MISTAKES])
def test_a_mistake_gives_an_error_check_naming_its_key(folder, tmp_path, name, toml, manifest, code, key, word):
    d = _variant(folder, tmp_path / "f", toml, manifest)
    checks = {c.code: c for c in ldvkit.check_folder(d).checks}
    assert code in checks, (name, [c.to_json() for c in checks.values()])
    c = checks[code]
    assert c.severity == "error" and key in c.keys and word in c.message and c.code in CODES


def test_the_good_folder_gives_no_error_or_warning(folder):
    checks = ldvkit.check_folder(folder).checks
    assert [c.to_json() for c in checks if c.severity in ("error", "warning")] == []


@pytest.mark.parametrize("factor", [1000.0, 0.01, 25.4])
@pytest.mark.parametrize("what", ["scale", "angle", "diameters", "v0"])
def test_unit_errors_no_check_was_written_for(folder, tmp_path, what, factor):
    """Any factor on any of the four scale quantities: an error-severity check, or a refusal naming the key."""
    edit = {"scale": (_scale_numbers("scale_m_s_per_V", factor), None),
            "angle": (_scale_numbers("angle_deg", factor), None),
            "diameters": (_scale_numbers(r"\w*diameter_mm", factor), None),
            "v0": (None, _v0_times(factor))}[what]
    d = _variant(folder, tmp_path / "f", *edit)
    try:
        checks = ldvkit.check_folder(d).checks
    except ValueError as e:          # refused when read (e.g. an angle beyond 90 degrees), naming the key
        assert {"scale": "scale_m_s_per_V", "angle": "angle_deg", "diameters": "diameter",
                "v0": "striker_velocity"}[what] in str(e)
        return
    assert any(c.severity == "error" for c in checks), [c.to_json() for c in checks]


def test_wrong_trigger_polarity_is_diagnosed(folder, tmp_path):
    d = _variant(folder, tmp_path / "f", _sub(r"^polarity = .*$", "polarity = -1"))
    with pytest.raises(ValueError, match=r"trigger_polarity: .*swings the other way, to \+4(\.\d+)? V: set \[trigger\] "
                                         r"polarity = 1"):
        ldvkit.check_folder(d)


def test_the_same_channel_for_ldv_and_trigger_is_refused(folder, tmp_path):
    d = _variant(folder, tmp_path / "f", lambda t: t.replace('channel = "2"', 'channel = "1"'))
    with pytest.raises(ValueError, match="ldv.channel and trigger.channel are both '1'"):
        ldvkit.read_folder(d)


def test_a_misspelt_table_is_named_with_a_did_you_mean(folder, tmp_path):
    d = _variant(folder, tmp_path / "f", _sub(r"^\[trigger\]", "[triger]"))
    # the defaults then name channel CH2, which a Keysight export does not have: nothing readable, one cause
    with pytest.raises(ValueError) as e:
        ldvkit.check_folder(d)
    msg = str(e.value)
    assert "all 28 shots: trigger channel 'CH2'" in msg and "did you mean '2'?" in msg
    assert "unused_table: experiment.toml table [triger] is not used by ldvkit; did you mean [trigger]?" in msg
    assert msg.count("p01_r1.csv") == 1                    # the cause once, one example file


def test_unused_table_is_a_warning_and_foreign_tables_are_not():
    base = "[chain]\nmaterial = \"chrome_steel\"\nheavy_diameter_mm = 19.05\nn_beads = 4\n[striker]\ndiameter_mm = 19.05\n"
    exp = parse_experiment(base + "[ldv]\nangle_deg = 45\n[triger]\npolarity = 1\n[synth]\nseed = 1\n")
    checks = run_checks(experiment=exp, shotset=None, records=[], meas=None)
    assert [(c.code, c.severity, c.keys) for c in checks] == [("unused_table", "warning", ["triger"])]
    assert "did you mean [trigger]?" in checks[0].message
    assert run_checks(experiment=parse_experiment(base + "[run]\ntitle = 'x'\n[checks]\nmin_ok = 0.9\n"),
                      shotset=None, records=[], meas=None) == []


def test_thresholds_come_from_the_checks_table(folder, tmp_path):
    # a tolerance of 1e-6 on the speed makes the (good) folder fail: the table is read
    d = _variant(folder, tmp_path / "f", lambda t: t + "\n[checks]\nspeed_tolerance = 1e-6\n")
    assert "speed_vs_model" in [c.code for c in ldvkit.check_folder(d).checks]
    with pytest.raises(ValueError, match="checks.min_ok"):
        parse_experiment("[chain]\nmaterial = \"chrome_steel\"\nheavy_diameter_mm = 19.05\nn_beads = 4\n[striker]\ndiameter_mm = 19.05\n"
                         "[checks]\nmin_ok = 2\n")
    assert set(defaults.CHECKS) >= {"energy_excess", "speed_tolerance", "v0_factor", "min_ok"}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ldvkit", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT)


def test_exit_codes_banner_and_terminal(folder, tmp_path):
    bad = _variant(folder, tmp_path / "bad", _sub(r"^scale_m_s_per_V = .*$", "scale_m_s_per_V = 125.0"))
    p = _cli("report", bad, "-o", tmp_path / "out", "-q", "-j", "1")
    assert p.returncode == 3, p.stderr
    assert "error [first_bead_velocity]" in p.stderr and "scale_m_s_per_V (125 (m/s)/V)" in p.stderr   # -q: still said
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert {c["code"] for c in s["checks"]} >= {"first_bead_velocity", "energy_exceeds_input"}
    assert all(set(c) == {"code", "severity", "message", "keys", "shots"} for c in s["checks"])
    page = (tmp_path / "out" / "report.html").read_text()
    assert page.index('class="banner error"') < page.index('id="inventory"')
    # too few ok shots: --min-ok turns it into an error
    p = _cli("report", folder, "-o", tmp_path / "out2", "-q", "-j", "1", "--min-ok", "1.0")
    assert p.returncode == 0, p.stderr
    p = _cli("report", folder, "-o", tmp_path / "out3", "-q", "-j", "1", "--window=-1e-4,4e-3")
    assert p.returncode == 1 and "does not fit the records" in p.stderr and "cover at most -0.2..1.799 ms" in p.stderr


def _without_v0(src, dst):
    d = _variant(src, dst, manifest=lambda c: ",".join(c[:3]))
    (d / "shots.csv").write_text((d / "shots.csv").read_text().replace(",striker_velocity_m_s", ""))
    return d


def test_shots_without_v0_are_estimated_and_all_kept(folder, tmp_path):
    d = _without_v0(folder, tmp_path / "f")
    truth = {s["file"]: s["striker_velocity_m_s"] for s in json.loads((d / "truth.json").read_text())["shots"]}
    fa = ldvkit.check_folder(d)
    recs = fa.processed.records
    assert all(r.ok for r in recs) and fa.smap.provenance["stitching"] == "rescaled (estimated v0)"
    assert [c.to_json() for c in fa.checks if c.severity in ("error", "warning")] == []
    est = np.array([r.v0_estimated_m_s for r in recs])
    true = np.array([truth[r.file] for r in recs])
    # the scale is anchored on the nominal as the mean of the shots: off by the sample mean's own scatter
    k = float(np.exp(np.mean(np.log(est / true))))
    assert abs(k - 1) <= 3 * np.std(np.log(true)) / np.sqrt(true.size) + 1e-3
    assert abs(np.exp(np.mean(np.log(est))) - 0.94) < 1e-9
    rel = est / true / k - 1                                   # each shot against the others: the trigger's noise
    assert np.sqrt(np.mean(rel ** 2)) < 2e-3
    assert all(r.v0_estimated_std_m_s > 0 for r in recs)
    # the map: within 1 % (RMS) of the one stitched with the true v0s on the same anchor
    ref_dir = _variant(folder, tmp_path / "ref", manifest=lambda c: ",".join(c[:3] + [repr(truth[c[0]] * k)]))
    ref = ldvkit.check_folder(ref_dir).smap
    common, i, j = np.intersect1d(np.round(fa.smap.t / 1e-7), np.round(ref.t / 1e-7), return_indices=True)
    assert common.size > 0.99 * ref.t.size                 # the energy curve and the map cover the whole window
    diff = fa.smap.v[..., i] - ref.v[..., j]
    assert np.sqrt(np.nanmean(diff ** 2)) < 0.01 * np.sqrt(np.nanmean(ref.v[..., j] ** 2))
    assert np.nanmax(np.abs(diff)) < 0.02 * np.nanmax(np.abs(ref.v))
    n_e, n_ref = (np.isfinite(q.meas.energy["mean"]).sum() for q in (fa, ldvkit.check_folder(ref_dir)))
    assert n_e >= 0.99 * n_ref > 0


def _merge(a, b, dst, *, drop_v0=True):
    """Folder `a` plus folder `b`'s shots as further repetitions (b's files renamed), one manifest."""
    dst.mkdir()
    shutil.copy(a / "experiment.toml", dst / "experiment.toml")
    rows_a = (a / "shots.csv").read_text().splitlines()
    rows_b = (b / "shots.csv").read_text().splitlines()[1:]
    n_rep = max(int(r.split(",")[2]) for r in rows_a[1:])
    out = [rows_a[0]]
    for r in rows_a[1:]:
        shutil.copy(a / r.split(",")[0], dst / r.split(",")[0])
        out.append(r)
    for r in rows_b:
        c = r.split(",")
        name = "b_" + c[0]
        shutil.copy(b / c[0], dst / name)
        out.append(",".join([name, c[1], str(int(c[2]) + n_rep)] + c[3:]))
    if drop_v0:
        out = [",".join(r.split(",")[:3]) for r in out]
    (dst / "shots.csv").write_text("\n".join(out) + "\n")
    return dst


def test_two_velocity_groups_without_the_column(folder, tmp_path):
    # the same sensor and amplifier: the trigger's gain (V/N) is the slow group's, so its peak grows as v0^(6/5)
    cfg = synth.SynthConfig(v0_m_s=1.5, trigger_peak_V=4.0 * (1.5 / 0.94) ** 1.2)
    fast = synth.make_folder("R1", tmp_path / "fast", repetitions=2, particles=list(range(1, 15)), seed=6,
                             format="keysight", config=cfg)
    gains = [json.loads((f / "truth.json").read_text())["trigger_gain_V_per_N"] for f in (folder, fast)]
    assert gains[1] == pytest.approx(gains[0], rel=1e-3)
    d = _merge(folder, fast, tmp_path / "both")
    fa = ldvkit.check_folder(d)
    recs = fa.processed.records
    assert all(r.ok for r in recs), [r.reason for r in recs if not r.ok]
    groups = fa.processed.options["v0_estimate"]["groups"]
    assert [g["n"] for g in groups] == [28, 28]
    fast_v0 = [r.v0_estimated_m_s for r in recs if r.file.startswith("b_")]
    slow_v0 = [r.v0_estimated_m_s for r in recs if not r.file.startswith("b_")]
    assert np.exp(np.mean(np.log(slow_v0))) == pytest.approx(0.94, rel=1e-9)   # the nominal anchors its group
    assert np.mean(fast_v0) == pytest.approx(1.5, rel=0.02)
    assert not [c for c in fa.checks if c.severity == "error"]


def test_one_file_saved_twice_is_read_once(folder, tmp_path):
    d = _variant(folder, tmp_path / "f")
    shutil.copy(d / "p03_r2.csv", d / "p03_r2 - Copy.csv")
    rows = (d / "shots.csv").read_text().splitlines()
    row = next(r for r in rows if r.startswith("p03_r2.csv"))
    rows.append(row.replace("p03_r2.csv", "p03_r2 - Copy.csv").replace(",3,2,", ",4,3,"))
    (d / "shots.csv").write_text("\n".join(rows) + "\n")
    fa = ldvkit.check_folder(d)
    dup = [c for c in fa.checks if c.code == "duplicate_content"]
    assert dup and dup[0].severity == "warning" and "p03_r2 - Copy.csv" in dup[0].message
    assert {r.file for r in fa.processed.records} == {r.split(",")[0] for r in rows[1:-1]}


@pytest.mark.parametrize("case, fmt, reps", [("AR1", "native", 1), ("AR2", "tektronix", 3), ("R2", "picoscope", 1),
                                            ("R1", "native", 5)])
def test_no_false_alarm_on_synth_cases(tmp_path, case, fmt, reps):
    d = synth.make_folder(case, tmp_path / case, repetitions=reps, particles=list(range(1, 13)), seed=11,
                          format=fmt)
    checks = ldvkit.check_folder(d).checks
    assert [c.to_json() for c in checks if c.severity in ("error", "warning")] == []


@pytest.mark.parametrize("name", ["R1", "AR1_dissipative"]
                         + [pytest.param(n, marks=pytest.mark.slow) for n in ("AR1", "AR2", "R2")])
def test_no_false_alarm_on_sample_data(name):
    """No error or warning on good data, a realistic dissipation (AR1_dissipative: dashpot e = 0.99) included."""
    fa = ldvkit.check_folder(ROOT / "sample_data" / name)
    assert [c.to_json() for c in fa.checks if c.severity in ("error", "warning")] == []
    if name == "AR1_dissipative":          # the loss shows as energy below the lossless model, not as an alarm
        from ldvkit.report.summary import headline
        last = headline(fa.meas, fa.sim_q, fa.smap)["model_comparison"]["energy_ratio"][-1]
        assert 0.8 < last["ratio"] < 0.95
