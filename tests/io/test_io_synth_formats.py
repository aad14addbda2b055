"""``ldvkit synth --format`` for rehearsing the binary readers and the per-channel pair (issue 19, section 3):
Keysight/Agilent ``.bin``, UFF58b and the Tektronix TDS one-file-per-channel pair, written by the package's writers
(:mod:`ldvkit.io._writers`), read back with the values the synthetic acquisition made, and through ``ldvkit report``
with the impact times of ``truth.json``.
"""
import json
import warnings

import numpy as np
import pytest

from ldvkit import synth
from ldvkit.cli import main
from ldvkit.io import read_folder, read_records, write_shot
from ldvkit.synth.config import FORMATS

LSB = synth.SynthConfig().adc_lsb_V
NEW = ("keysight-bin", "uff58", "tektronix-tds")


@pytest.fixture(scope="module")
def run():
    return synth.generate("AR2", repetitions=2, particles=[1, 3, 5], n_beads=6, seed=21)


def test_synth_offers_the_formats():
    assert set(NEW) <= set(FORMATS)


@pytest.mark.parametrize("fmt", NEW)
def test_synth_format_round_trip(run, tmp_path, fmt):
    folder = synth.write_folder(run, tmp_path / fmt, format=fmt)
    rows = (folder / "shots.csv").read_text().splitlines()[1:]
    ext = {"keysight-bin": ".bin", "uff58": ".uff", "tektronix-tds": ".csv"}[fmt]
    for r in rows:
        files = r.split(",")[0].split("+")
        assert all(f.endswith(ext) for f in files) and len(files) == (2 if fmt == "tektronix-tds" else 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                           # headers agree with experiment.toml
        back = read_folder(folder)
    assert back.errors == [] and len(back) == len(run.shots)
    names = {"keysight-bin": ("1", "2"), "uff58": ("Vib", "Ref1"), "tektronix-tds": ("CH1", "CH2")}[fmt]
    assert (back.experiment.ldv.channel, back.experiment.trigger.channel) == names
    for orig, got in zip(run.shots, sorted(back, key=lambda s: (s.meta.particle, s.meta.repetition))):
        assert got.meta.ldv_channel == names[0] and got.meta.trigger_channel == names[1]
        np.testing.assert_allclose(got.time, orig.time, rtol=0, atol=1e-9 * orig.sample_interval)
        if fmt == "keysight-bin":                                # float32 records: every ADC code kept
            np.testing.assert_array_equal(np.rint(got.ldv / LSB), np.rint(orig.ldv / LSB))
            np.testing.assert_array_equal(np.rint(got.trigger / LSB), np.rint(orig.trigger / LSB))
        else:
            np.testing.assert_array_equal(got.ldv, orig.ldv)
            np.testing.assert_array_equal(got.trigger, orig.trigger)


def test_uff58_writer_is_one_record_and_keeps_over_range(run, tmp_path):
    s0 = run.shots[0]
    ldv = s0.ldv.copy()
    ldv[5] = np.inf                                              # an over-range sample
    shot = type(s0)(s0.time, dict(s0.channels, **{s0.meta.ldv_channel: ldv}), dict(s0.units), s0.meta)
    p, = write_shot(shot, tmp_path / "a.uff", format="uff58")
    recs = read_records(p)
    assert len(recs) == 1 and list(recs[0].channels) == ["Vib", "Ref1"]
    assert recs[0].meta.header["point"] == shot.meta.particle
    assert np.isposinf(recs[0].channels["Vib"][5]) and recs[0].saturated
    q, = write_shot(shot, tmp_path / "a.bin", format="keysight-bin")
    b = read_records(q)
    assert len(b) == 1 and list(b[0].channels) == ["1", "2"] and np.isposinf(b[0].channels["1"][5])


def test_binary_writers_refuse_uneven_time(run, tmp_path):
    shot = run.shots[0]
    t = shot.time.copy()
    t[10:] += 0.3 * shot.sample_interval
    odd = type(shot)(t, dict(shot.channels), dict(shot.units), shot.meta)
    for fmt in ("keysight-bin", "uff58"):
        with pytest.raises(ValueError, match="uneven time axis"):
            write_shot(odd, tmp_path / f"x.{fmt}", format=fmt)


def test_synth_cli_uff_folder_reports_truth(tmp_path, fmt="uff58"):
    """(The Keysight .bin path through the report: tests/test_io_binary_report.py.)"""
    folder = tmp_path / "d"
    assert main(["synth", "--case", "AR2", "--beads", "5", "--repetitions", "2", "--particles", "1-3", "--seed", "5",
                 "--format", fmt, "-o", str(folder), "-q"]) == 0
    out = tmp_path / "out"
    assert main(["report", str(folder), "-o", str(out), "-q", "--no-compare-sim", "--jobs", "1"]) == 0
    s = json.loads((out / "summary.json").read_text())
    truth = {e["file"]: e for e in json.loads((folder / synth.TRUTH_FILE).read_text())["shots"]}
    ok = [e for e in s["shots"] if e["status"] == "ok"]
    assert len(ok) == 6
    for e in ok:
        assert e["impact_time_s"] == pytest.approx(truth[e["file"]]["impact_time_s"], abs=0.5e-6), e["file"]
