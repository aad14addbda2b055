"""End-to-end robustness of ``ldvkit report`` on shot folders unlike ``sample_data``: instrument layouts,
hand-edited manifests and setups, short records, bad shots.  Every folder is made by ``ldvkit.synth`` and
edited as another tool or a user would; numbers are checked against its ``truth.json``.

Tolerance: ``impact_time_s`` within 0.2 us (0.2 sample at 1 MHz) of the true impact on the file's own axis,
per ok shot (the synthetic default gives < 0.1 us).
"""
import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import ldvkit.io as lio
from ldvkit import synth
from ldvkit.cli import main

CONTRACT_KEYS = {"ldvkit_version", "n_shots", "shots", "bad_shots", "ignored_files", "particles", "repetitions",
                 "stitching", "energy", "pulse_speed_m_s", "pulse_speed_profile", "wavelength_particles"}
SHOT_KEYS = {"file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s"}
TOL_S = 0.2e-6


def _digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _truth(folder: Path) -> dict:
    return {s["file"]: s for s in json.loads((folder / synth.TRUTH_FILE).read_text())["shots"]}


def _report(folder: Path, out: Path) -> tuple[int, dict | None]:
    before = _digest(folder)
    rc = main(["report", str(folder), "-o", str(out), "-q", "--no-compare-sim", "--jobs", "1"])
    assert _digest(folder) == before, "the shot folder was modified"
    assert not any(p.name in ("summary.json", "report.html") for p in folder.rglob("*"))
    if rc != 0:
        return rc, None
    s = json.loads((out / "summary.json").read_text())
    assert CONTRACT_KEYS <= set(s)
    assert {"t_s", "mean", "std", "n"} <= set(s["energy"])
    assert {"particle", "speed_m_s"} <= set(s["pulse_speed_profile"])
    assert s["stitching"] in ("rescaled", "rescaled (estimated v0)", "raw")
    assert s["n_shots"] == len(s["shots"])
    for e in s["shots"]:
        assert SHOT_KEYS <= set(e)
        assert (e["reason"] is None) == (e["status"] == "ok")
    # bad_shots: the rejected entries again, with their identity (issue 9: particle, repetition, v0)
    keys = ("file", "reason", "particle", "repetition", "striker_velocity_m_s")
    assert s["bad_shots"] == [{k: e[k] for k in keys} for e in s["shots"] if e["status"] == "rejected"]
    return rc, s


def _check_impacts(s: dict, truth: dict) -> int:
    """Every ok shot's impact time against the truth; returns how many were checked."""
    n = 0
    for e in s["shots"]:
        if e["status"] == "ok":
            t = truth[e["file"]]
            assert e["impact_time_s"] == pytest.approx(t["impact_time_s"], abs=TOL_S), e["file"]
            n += 1
    return n


def _set(folder: Path, table: str, key: str, value: str) -> None:
    """Set ``key = value`` (TOML text) in ``[table]`` of the folder's experiment.toml."""
    lines, out, cur, done = (folder / "experiment.toml").read_text().splitlines(), [], None, False
    for ln in lines + ["[end]"]:
        if ln.startswith("["):
            if cur == table and not done:
                out.append(f"{key} = {value}")
                done = True
            cur = ln.strip("[] ")
        if cur == table and ln.split("=")[0].strip() == key:
            out.append(f"{key} = {value}")
            done = True
            continue
        out.append(ln)
    (folder / "experiment.toml").write_text("\n".join(out[:-1]) + "\n")


def test_records_shorter_than_default_window(tmp_path):
    """An instrument set to 1 ms after the trigger and 50 us before it (the default window is -0.1..1.5 ms):
    the shots are aligned on the window the records cover instead of all being rejected at the edge."""
    cfg = synth.SynthConfig(pre_trigger_s=5e-5, post_trigger_s=1e-3)
    folder = synth.make_folder("AR2", tmp_path / "short", repetitions=2, n_beads=8, config=cfg, seed=21)
    rc, s = _report(folder, tmp_path / "out")
    assert rc == 0
    assert s["n_shots"] == 16 and not s["bad_shots"]
    assert _check_impacts(s, _truth(folder)) == 16
    assert any("default window" in n for n in s["notes"])
    assert s["particles"] == list(range(1, 9))
    assert 0 < s["energy"]["t_s"][-1] < 1e-3 and s["energy"]["t_s"][0] < 0
    assert np.isfinite(s["pulse_speed_m_s"]) and 300 < s["pulse_speed_m_s"] < 1000


def test_tds_channel_files_windows_manifest_negative_trigger(tmp_path):
    """Tektronix TDS one-file-per-channel shots joined with ``+``, in subfolders, listed by a Windows
    manifest (BOM, CRLF, ``\\``) without striker velocities; trigger wired with negative polarity and the
    experiment naming the channels the other way round (the ``+`` order wins); one shot whose trigger never
    crosses; an unrelated binary file."""
    src = synth.make_folder("AR2", tmp_path / "src", repetitions=2, n_beads=8, seed=22)
    truth = _truth(src)
    folder = tmp_path / "tds"
    folder.mkdir()
    shutil.copy(src / "experiment.toml", folder / "experiment.toml")
    _set(folder, "trigger", "polarity", "-1")
    _set(folder, "ldv", "channel", '"CH2"')
    _set(folder, "trigger", "channel", '"CH1"')
    rows, new_truth = ["file,particle,repetition"], {}
    dead = sorted(truth)[5]
    for i, name in enumerate(sorted(truth)):
        t = truth[name]
        shot = lio.read_shot(src / name)
        shot.channels[shot.meta.trigger_channel] = (np.zeros_like(shot.trigger) if name == dead
                                                    else -shot.trigger)
        sub = folder / f"particle {t['particle']}" / "scope"
        sub.mkdir(parents=True, exist_ok=True)
        paths = lio.write_shot(shot, sub / f"F{i:04d}.CSV", format="tektronix-tds")
        cell = "+".join(f"particle {t['particle']}\\scope\\{p.name}" for p in paths)
        rows.append(f"{cell},{t['particle']},{t['repetition']}")
        new_truth[cell.replace("\\", "/")] = t
        new_truth[cell] = t
    (folder / "shots.csv").write_bytes(b"\xef\xbb\xbf" + "\r\n".join(rows).encode() + b"\r\n")
    (folder / "notes.bin").write_bytes(bytes(range(256)))
    rc, s = _report(folder, tmp_path / "out")
    assert rc == 0
    assert s["n_shots"] == 16
    assert _check_impacts(s, new_truth) == 15
    (bad,) = s["bad_shots"]
    assert dead not in bad["file"] and new_truth[bad["file"]]["file"] == dead
    assert bad["reason"].startswith("no impact found")
    assert "notes.bin" in s["ignored_files"]
    ok = [e for e in s["shots"] if e["status"] == "ok"]
    # no striker velocity: each estimated from its trigger peak (negative polarity handled), none left unknown
    true_v0 = {c: t["striker_velocity_m_s"] for c, t in new_truth.items()}
    assert all(e["striker_velocity_m_s"] is None and "v0 unknown" not in e["flags"] for e in ok)
    err = [e["v0_estimated_m_s"] / true_v0[e["file"]] - 1 for e in ok]
    assert np.sqrt(np.mean(np.square(err))) < 0.02


def test_tdms_records_custom_channel_names(tmp_path):
    """One TDMS file per particle, one group per repetition (``file#k``), instrument channel names."""
    nptdms = pytest.importorskip("nptdms")
    src = synth.make_folder("AR1", tmp_path / "src", repetitions=2, n_beads=8, seed=23)
    truth = _truth(src)
    folder = tmp_path / "tdms"
    folder.mkdir()
    shutil.copy(src / "experiment.toml", folder / "experiment.toml")
    _set(folder, "ldv", "channel", '"LDV Velocity"')
    _set(folder, "trigger", "channel", '"Piezo Force"')
    rows, new_truth = ["file,particle,repetition,striker_velocity_m_s"], {}
    for p in range(1, 9):
        with nptdms.TdmsWriter(str(folder / f"part{p}.tdms")) as w:
            for k in (1, 2):
                name = next(n for n, t in truth.items() if t["particle"] == p and t["repetition"] == k)
                shot = lio.read_shot(src / name)
                props = {"wf_increment": shot.sample_interval, "wf_start_offset": float(shot.time[0])}
                g = f"Shot {k}"
                w.write_segment([nptdms.GroupObject(g),
                                 nptdms.ChannelObject(g, "LDV Velocity", shot.ldv, properties=props),
                                 nptdms.ChannelObject(g, "Piezo Force", shot.trigger, properties=props)])
                new_truth[f"part{p}.tdms#{k}"] = truth[name]
                rows.append(f"part{p}.tdms#{k},{p},{k},{truth[name]['striker_velocity_m_s']}")
    (folder / "shots.csv").write_text("\n".join(rows) + "\n")
    rc, s = _report(folder, tmp_path / "out")
    assert rc == 0 and not s["bad_shots"]
    assert _check_impacts(s, new_truth) == 16
    for e in s["shots"]:
        assert e["striker_velocity_m_s"] == pytest.approx(new_truth[e["file"]]["striker_velocity_m_s"], abs=1e-9)


def test_duplicate_rows_and_foreign_output_refused(tmp_path):
    src = synth.make_folder("AR2", tmp_path / "src", repetitions=1, n_beads=4, seed=24)
    lines = (src / "shots.csv").read_text().splitlines()
    (src / "shots.csv").write_text("\n".join(lines + [lines[2]]) + "\n")
    rc, _ = _report(src, tmp_path / "out")
    assert rc == 1
    assert not (tmp_path / "out").exists()
    (src / "shots.csv").write_text("\n".join(lines) + "\n")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    rc, _ = _report(src, foreign)
    assert rc == 1
    assert [p.name for p in foreign.iterdir()] == ["thesis.tex"]


def test_generic_csv_on_an_absolute_time_axis(tmp_path):
    """A generic CSV export (channels named by its header, units in the names) whose time axis counts from
    the start of the acquisition run, here 3600 s before the shot: the impacts come out as on a trigger-zero
    axis (the onset fit's refinement used to stop at sqrt(eps) * 3600 s ~ 50 us tolerance, ~0.25 us off)."""
    src = synth.make_folder("AR2", tmp_path / "src", repetitions=2, n_beads=6, seed=25)
    truth = _truth(src)
    folder = tmp_path / "generic"
    folder.mkdir()
    shutil.copy(src / "experiment.toml", folder / "experiment.toml")
    _set(folder, "ldv", "channel", '"Velocity (V)"')
    _set(folder, "trigger", "channel", '"Force (V)"')
    rows, new_truth, off = ["file,particle,repetition,striker_velocity_m_s"], {}, 3600.0
    for name, t in truth.items():
        shot = lio.read_shot(src / name)
        body = "\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in
                         zip((shot.time + off).tolist(), shot.ldv.tolist(), shot.trigger.tolist()))
        out = name.replace(".csv", "_export.csv")
        (folder / out).write_text("Time (s),Velocity (V),Force (V)\n" + body + "\n")
        rows.append(f"{out},{t['particle']},{t['repetition']},{t['striker_velocity_m_s']}")
        new_truth[out] = dict(t, impact_time_s=t["impact_time_s"] + off)
    (folder / "shots.csv").write_text("\n".join(rows) + "\n")
    rc, s = _report(folder, tmp_path / "out")
    assert rc == 0 and not s["bad_shots"]
    assert _check_impacts(s, new_truth) == 12
    # the window the records cover (issue 9: no longer the fixed -0.1..1.5 ms) lies on the recorder's
    # 1 us step (the rebuilt axis' step is 1e-6 s to ~1e-10 relative) and holds the former window whole
    t_s = np.asarray(s["energy"]["t_s"])
    assert t_s[0] < -1e-4 and t_s[-1] > 1.5e-3
    assert np.allclose(t_s / 1e-6, np.round(t_s / 1e-6), rtol=0, atol=1e-3)


def test_particle_beyond_the_chain_is_rejected_not_fatal(tmp_path):
    """A manifest row numbering a particle past the chain's last bead: that shot is rejected with the
    reason; the others make the report (it used to fail as a whole on the map's particle range)."""
    folder = synth.make_folder("AR2", tmp_path / "f", repetitions=2, n_beads=5, seed=26)
    lines = (folder / "shots.csv").read_text().splitlines()
    row = lines[-1].split(",")
    row[1] = "9"
    (folder / "shots.csv").write_text("\n".join(lines[:-1] + [",".join(row)]) + "\n")
    rc, s = _report(folder, tmp_path / "out")
    assert rc == 0
    (bad,) = s["bad_shots"]
    assert bad["file"] == row[0] and bad["reason"].startswith("particle 9 is not in the chain of 5 beads")
    assert s["particles"] == [1, 2, 3, 4, 5] and s["n_shots"] == 10
    assert _check_impacts(s, _truth(folder)) == 9
    assert s["missing"] == [{"particle": 5, "repetitions": [2]}]
