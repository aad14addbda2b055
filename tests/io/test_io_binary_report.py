"""A synthetic experiment written as binary instrument records goes through ``ldvkit report`` like CSVs:
UFF58 (pyuff's writer; the LDV channel already in m/s, the piezo trigger a reference channel in V, one point per
shot) and a segmented Keysight ``.bin`` (built from the AGxx layout; one file per particle, one segment per
repetition).  Impact times within 0.5 us of ``truth.json`` on the file's own axis.
"""
import json
import re
from pathlib import Path

import numpy as np
import pytest

import _binfiles as B
import ldvkit.io as lio
from ldvkit import synth
from ldvkit.align import to_velocity
from ldvkit.cli import main

TOL_S = 0.5e-6


def _truth(folder: Path) -> dict:
    return {s["file"]: s for s in json.loads((folder / synth.TRUTH_FILE).read_text())["shots"]}


def _experiment(src: Path, dst: Path, ldv: str, trigger: str) -> None:
    text = (src / "experiment.toml").read_text()
    out, table = [], None
    for ln in text.splitlines():
        if ln.startswith("["):
            table = ln.strip("[] ")
        if table in ("ldv", "trigger") and ln.split("=")[0].strip() == "channel":
            ln = f'channel = "{ldv if table == "ldv" else trigger}"'
        out.append(ln)
    (dst / "experiment.toml").write_text("\n".join(out) + "\n")


def _report(folder: Path, out: Path) -> dict:
    rc = main(["report", str(folder), "-o", str(out), "-q", "--no-compare-sim", "--jobs", "1"])
    assert rc == 0
    return json.loads((out / "summary.json").read_text())


def _check(s: dict, truth: dict, n: int) -> None:
    ok = [e for e in s["shots"] if e["status"] == "ok"]
    assert len(ok) == n and not s["bad_shots"]
    for e in ok:
        assert e["impact_time_s"] == pytest.approx(truth[e["file"]]["impact_time_s"], abs=TOL_S), e["file"]


@pytest.fixture(scope="module")
def src(tmp_path_factory):
    return synth.make_folder("AR2", tmp_path_factory.mktemp("synth") / "src", repetitions=2, n_beads=5, seed=31)


def test_uff58_velocity_channel_round_trip(src, tmp_path):
    truth = _truth(src)
    scale = float(re.search(r"scale_m_s_per_V\s*=\s*([0-9.eE+-]+)", (src / "experiment.toml").read_text()).group(1))
    folder = tmp_path / "uff"
    folder.mkdir()
    _experiment(src, folder, "Vib", "Ref1")
    sets, rows, new_truth = [], ["file,particle,repetition,striker_velocity_m_s"], {}
    for k, (name, t) in enumerate(sorted(truth.items(), key=lambda kv: (kv[1]["particle"], kv[1]["repetition"])),
                                  start=1):
        shot = lio.read_shot(src / name)
        dt, t0 = shot.sample_interval, float(shot.time[0])
        sets.append(B.uff58_set(shot.ldv * scale, dt=dt, t0=t0, node=k, id1="Vib", unit="m/s", spec=11, binary=1,
                                ref_node=100, ref_dir=1))     # paired with the reference channel (node 100 +x)
        sets.append(B.uff58_set(shot.trigger, dt=dt, t0=t0, node=100, direction=1, id1="Ref1", unit="V", spec=0,
                                binary=1))
        rows.append(f"scan.uff#{k},{t['particle']},{t['repetition']},{t['striker_velocity_m_s']}")
        new_truth[f"scan.uff#{k}"] = t
    B.uff58(folder / "scan.uff", sets)
    (folder / "shots.csv").write_text("\n".join(rows) + "\n")
    rec = lio.read_records(folder / "scan.uff")
    assert len(rec) == len(truth) and rec[0].units == {"Vib": "m/s", "Ref1": "V"}
    # the velocity channel is used as it is (no decoder scale): the same velocity as the volt record x scale
    first = sorted(truth.items(), key=lambda kv: (kv[1]["particle"], kv[1]["repetition"]))[0][0]
    a, b = rec[0], lio.read_shot(src / first)
    a.meta.ldv_channel, a.meta.trigger_channel = "Vib", "Ref1"
    to_velocity(a, scale_m_s_per_V=123.0, angle_deg=30.0)
    to_velocity(b, scale_m_s_per_V=scale, angle_deg=30.0)
    np.testing.assert_allclose(a.channels["Vib"], b.ldv, rtol=1e-12, atol=1e-15)
    s = _report(folder, tmp_path / "out")
    _check(s, new_truth, len(truth))


def test_segmented_keysight_bin_round_trip(src, tmp_path):
    truth = _truth(src)
    folder = tmp_path / "bin"
    folder.mkdir()
    _experiment(src, folder, "1", "2")
    rows, new_truth = ["file,particle,repetition,striker_velocity_m_s"], {}
    for p in sorted({t["particle"] for t in truth.values()}):
        recs = []
        for name, t in sorted(truth.items(), key=lambda kv: kv[1]["repetition"]):
            if t["particle"] != p:
                continue
            shot = lio.read_shot(src / name)
            seg = t["repetition"]
            for label, data in (("1", shot.ldv), ("2", shot.trigger)):
                recs.append(dict(label=label, data=data.astype("f4"), x_origin=float(shot.time[0]),
                                 x_increment=shot.sample_interval, segment=seg, time_tag=0.5 * (seg - 1)))
            rows.append(f"p{p}.bin#{seg},{p},{seg},{t['striker_velocity_m_s']}")
            new_truth[f"p{p}.bin#{seg}"] = t
        B.keysight_bin(folder / f"p{p}.bin", recs)
    (folder / "shots.csv").write_text("\n".join(rows) + "\n")
    s = _report(folder, tmp_path / "out")
    _check(s, new_truth, len(truth))
