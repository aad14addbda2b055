"""Lazily read folders (issue 9, scale): shots that drop their samples and read them again from the file.

``io.read_folder(lazy=True)`` reads and checks every file, then releases each shot's samples;
``align.process`` reads each again, keeps only an ok shot's converted LDV samples until its trace is on
the grid, and releases it: the result must be the same as with every record held, and no record
may stay held.
"""
import pickle
import shutil

import numpy as np
import pytest

from ldvkit import Shot, align, stitch, synth
from ldvkit.align import shot_checks
from ldvkit.io import folder as folder_mod
from ldvkit.io import read_folder, write_shot
from ldvkit.records import ReasonCode


@pytest.fixture(scope="module")
def shot_folder(tmp_path_factory):
    r = synth.generate("R2", repetitions=3, particles=list(range(1, 9)), seed=12)
    return synth.write_folder(r, tmp_path_factory.mktemp("lazy") / "f")


def test_lazy_shots_hold_only_metadata_and_read_the_same_samples(shot_folder):
    eager = read_folder(shot_folder)
    lazy = read_folder(shot_folder, lazy=True)
    assert len(lazy) == len(eager) == 24 and lazy.errors == eager.errors
    for a, b in zip(eager, lazy):
        assert a.held and not b.held and b.releasable
        # the record's extent is known without reading the file again
        assert (b.n_samples, b.t0, b.t_last, b.duration) == (a.n_samples, a.t0, a.t_last, a.duration)
        assert b.sample_interval == a.sample_interval and b.meta == a.meta
        assert not b.held
        np.testing.assert_array_equal(b.time, a.time)          # read again on access ...
        assert b.held
        for name in a.channels:
            np.testing.assert_array_equal(b.channels[name], a.channels[name])
        b.release()                                              # ... and dropped again
        assert not b.held and b.n_samples == a.n_samples


def test_a_released_shot_pickles_without_its_samples(shot_folder):
    s = read_folder(shot_folder, lazy=True)[0]
    held = read_folder(shot_folder)[0]
    small, big = pickle.dumps(s), pickle.dumps(held)
    assert len(small) < 0.05 * len(big)                # the loader travels, not the samples
    back = pickle.loads(small)
    assert not back.held
    np.testing.assert_array_equal(back.ldv, held.ldv)  # a worker reads the file itself


def test_copy_of_a_released_shot_is_held_and_independent(shot_folder):
    s = read_folder(shot_folder, lazy=True)[0]
    c = s.copy()
    assert c.held and not c.releasable and not s.held
    c.channels[c.meta.ldv_channel][:] = 0.0
    assert np.any(s.ldv != 0.0)


@pytest.mark.parametrize("jobs", [1, 2])
def test_process_of_a_lazy_folder_equals_the_held_one_and_releases_every_shot(shot_folder, jobs):
    eager = read_folder(shot_folder)
    lazy = read_folder(shot_folder, lazy=True)
    pe = align.process(eager, progress=False)
    pl = align.process(lazy, progress=False, jobs=jobs)
    assert [r.to_json() for r in pl.records] == [r.to_json() for r in pe.records]
    np.testing.assert_array_equal(pl.t, pe.t)
    np.testing.assert_array_equal(pl.traces, pe.traces)
    assert not any(s.held for s in lazy)                 # no raw record stays in memory
    assert all(it._conversion.velocity is None for it in pl.items)
    # sources and aligned shots are still there on demand (read again), and equal
    for a, b in zip(pe.items[:3], pl.items[:3]):
        np.testing.assert_array_equal(b.source.ldv, a.source.ldv)
        np.testing.assert_array_equal(b.aligned.ldv, a.aligned.ldv)
    assert not any(s.held for s in lazy)
    # stitching to another v0 rebuilds traces from the sources: the same map
    me = stitch.stitch(pe, pe.experiment, v0_nominal=1.01 * pe.v0_nominal)
    ml = stitch.stitch(pl, pl.experiment, v0_nominal=1.01 * pl.v0_nominal)
    np.testing.assert_array_equal(ml.v, me.v)


def test_a_file_changed_after_reading_is_rejected_as_unreadable(shot_folder, tmp_path):
    f = shutil.copytree(shot_folder, tmp_path / "copy")
    lazy = read_folder(f, lazy=True)
    victim = lazy[4]
    # the file is rewritten shorter between the read and the alignment
    held = read_folder(f)[4]
    short = Shot(held.time[:-10], {k: v[:-10] for k, v in held.channels.items()}, held.units, held.meta)
    write_shot(short, f / victim.meta.source)
    with pytest.raises(ValueError, match="changed since it was first read"):
        _ = victim.time
    p = align.process(lazy, progress=False)
    rec = next(r for r in p.records if r.file == victim.meta.source)
    assert rec.reason_code is ReasonCode.UNREADABLE and "changed since it was first read" in rec.reason
    assert (rec.particle, rec.repetition) == (victim.meta.particle, victim.meta.repetition)
    assert sum(r.ok for r in p.records) == len(lazy) - 1


def test_records_of_a_multi_record_file_are_parsed_once_when_read_again(tmp_path, monkeypatch):
    exp = (tmp_path / "experiment.toml")
    exp.write_text('[chain]\nmaterial = "chrome_steel"\nheavy_diameter_mm = 19.05\nlight_diameter_mm = 15.978\n'
                   'n_beads = 34\n[striker]\ndiameter_mm = 19.05\nvelocity_m_s = 0.94\n'
                   '[ldv]\nangle_deg = 45\nscale_m_s_per_V = 0.25\nchannel = "CH1"\n[trigger]\nchannel = "CH2"\n')
    n_seg = 4
    lec = ["LECROYWR6100A,13017,Waveform", f"Segments,{n_seg},SegmentSize,3", "Segment,TrigTime,TimeSinceSegment1"]
    lec += [f"#{k},t{k},{k}" for k in range(1, n_seg + 1)] + ["Time,CH1,CH2"]
    lec += [f"{j}e-6,{10 * k + j},0" for k in range(n_seg) for j in range(3)]
    (tmp_path / "lec.csv").write_text("\n".join(lec) + "\n")
    (tmp_path / "shots.csv").write_text("file,particle,repetition\n"
                                        + "".join(f"lec.csv#{k},1,{k}\n" for k in range(1, n_seg + 1)))
    calls = []
    real = folder_mod._read_one
    monkeypatch.setattr(folder_mod, "_read_one", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    ss = read_folder(tmp_path, lazy=True)
    assert len(calls) == 1 and not any(s.held for s in ss)
    got = [s.ldv.tolist() for s in ss]                   # every record read again: one more parse, not four
    assert got == [[10.0 * k + j for j in range(3)] for k in range(n_seg)]
    assert len(calls) == 2


@pytest.mark.parametrize("dt_factor", [None, 2.5])
def test_an_explicit_window_keeps_only_the_samples_its_traces_use(shot_folder, monkeypatch, dt_factor):
    kept = []
    real = shot_checks._kept_range
    monkeypatch.setattr(shot_checks, "_kept_range",
                        lambda conv, rec, opts, n: kept.append((real(conv, rec, opts, n), n)) or kept[-1][0])
    eager = read_folder(shot_folder)
    dt = None if dt_factor is None else dt_factor * eager[0].sample_interval   # a coarser grid: a longer kernel
    window = (-5e-5, 4e-4)
    pe = align.process(eager, t_window=window, dt=dt, progress=False)
    assert kept == []                                    # held shots keep nothing: they are there already
    pl = align.process(read_folder(shot_folder, lazy=True), t_window=window, dt=dt, progress=False)
    assert len(kept) == sum(r.ok for r in pl.records) > 0
    assert all(0 < hi - lo < 0.5 * n for (lo, hi), n in kept)      # the window is a small part of each record
    assert [r.to_json() for r in pl.records] == [r.to_json() for r in pe.records]
    np.testing.assert_array_equal(pl.traces, pe.traces)            # the same samples under the kernel: exact
