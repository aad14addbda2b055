"""Each shot file is read and parsed once per report (issue 20 §2): the alignment's first stage runs on each
shot as the folder reader reads it (:class:`ldvkit.align.ReadPass`), and gives what ``align.process`` of the
lazily read folder gives, which reads every file a second time.

A read is counted where every format reader starts: ``ldvkit.io.api.open_bytes`` (detection and parsing of
one file's bytes).
"""
import collections
import json
import shutil

import numpy as np
import pytest

import ldvkit
from ldvkit import align, stitch, synth
from ldvkit.align import memory
from ldvkit.io import api, read_folder, write_shot
from ldvkit.records import ReasonCode


@pytest.fixture(scope="module")
def shot_folder(tmp_path_factory):
    r = synth.generate("R1", repetitions=2, particles=list(range(1, 7)), seed=3)
    return synth.write_folder(r, tmp_path_factory.mktemp("once") / "f")


@pytest.fixture
def reads(monkeypatch):
    """``{file: times its bytes were opened by a format reader}``, for what runs in this process."""
    count = collections.Counter()
    real = api.open_bytes

    def counting(path, *a, **k):
        count[str(path)] += 1
        return real(path, *a, **k)
    monkeypatch.setattr(api, "open_bytes", counting)
    return count


def _shot_files(folder):
    return sorted(str(p) for p in folder.iterdir() if p.name.startswith("p"))


def _same(pa, pb):
    assert [r.to_json() for r in pa.records] == [r.to_json() for r in pb.records]
    np.testing.assert_array_equal(pa.t, pb.t)
    np.testing.assert_array_equal(pa.traces, pb.traces)
    assert pa.options == pb.options and pa.window == pb.window


def test_read_pass_reads_each_file_once_and_equals_process(shot_folder, reads, monkeypatch):
    # small arena buffers: the kept samples of one folder read span several of them
    monkeypatch.setattr(memory, "_ARENA_BLOCK", 20_000)
    stage = align.ReadPass()
    ss = read_folder(shot_folder, lazy=True, on_shot=stage)
    assert len(stage) == len(ss) == 12 and not any(s.held for s in ss)
    p_once = stage.process(ss)
    assert sorted(reads) == _shot_files(shot_folder) and set(reads.values()) == {1}
    assert len(p_once.items) == 12 and all(it._conversion.velocity is None for it in p_once.items)
    # the same as the two-read path (align.process reads each released shot again)
    reads.clear()
    lazy = read_folder(shot_folder, lazy=True)
    p_twice = align.process(lazy)
    assert set(reads.values()) == {2}
    _same(p_once, p_twice)
    # the aligned shot's processing log, without reading again, is the aligned shot's
    reads.clear()
    log = p_once.items[0].processing
    assert reads == {}
    assert log == p_once.items[0].aligned.meta.processing and log[-1].startswith("aligned: t = 0")
    assert sum(reads.values()) == 1                     # .aligned itself reads the shot again (on demand)


def test_read_pass_falls_back_to_process_when_it_does_not_apply(shot_folder):
    lazy = read_folder(shot_folder, lazy=True)
    # an explicit window, another polarity or method than the pass ran with: process itself (read again)
    for kw in ({"t_window": (-5e-5, 4e-4)}, {"method": "threshold"}, {"polarity": -1}):
        stage = align.ReadPass()
        ss = read_folder(shot_folder, lazy=True, on_shot=stage)
        try:
            want = align.process(lazy, **kw)
        except ValueError as e:                          # (a wrong polarity finds no impact anywhere)
            with pytest.raises(ValueError, match="no shot could be aligned"):
                stage.process(ss, **kw)
            assert "no shot could be aligned" in str(e)
            continue
        _same(stage.process(ss, **kw), want)
    # a pass is spent by its process(): a second call reads again, with the same result
    stage = align.ReadPass()
    ss = read_folder(shot_folder, lazy=True, on_shot=stage)
    first = stage.process(ss)
    _same(stage.process(read_folder(shot_folder, lazy=True)), first)
    with pytest.raises(RuntimeError, match="already ran"):
        stage(ss[0], ss.experiment)
    with pytest.raises(TypeError, match="unexpected"):
        align.ReadPass().process(ss, windw="records")


def test_read_pass_keeps_the_rejections(shot_folder, tmp_path):
    # a shot the checks reject (saturated LDV) is rejected the same way in the one-read path
    f = shutil.copytree(shot_folder, tmp_path / "f")
    held = read_folder(f)
    victim = held[3]
    victim.channels[victim.meta.ldv_channel][500:510] = np.inf
    write_shot(victim, f / victim.meta.source)
    stage = align.ReadPass()
    p = stage.process(read_folder(f, lazy=True, on_shot=stage))
    rec = next(r for r in p.records if r.file == victim.meta.source)
    assert rec.reason_code is ReasonCode.SATURATED
    _same(p, align.process(read_folder(f, lazy=True)))
    assert stitch.stitch(p, p.experiment).v.shape[1] == 6


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_report_reads_each_shot_file_exactly_once(shot_folder, reads, tmp_path, jobs):
    summary = ldvkit.build_report(shot_folder, tmp_path / "out", jobs=jobs)
    assert sorted(reads) == _shot_files(shot_folder)
    assert set(reads.values()) == {1}, reads
    # the shot table is the records' JSON, as written
    on_disk = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert on_disk["shots"] == summary["shots"]
    assert len(summary["shots"]) == 12 and all(e["status"] == "ok" for e in summary["shots"])


def test_a_report_with_an_explicit_window_reads_twice_and_says_the_same(shot_folder, reads, tmp_path):
    # (the documented exception: an explicit window's first stage needs every shot's v0 and interval first)
    a = ldvkit.build_report(shot_folder, tmp_path / "a", jobs=1, t_window=(-5e-5, 4e-4))
    assert set(reads.values()) == {2}
    reads.clear()
    b = ldvkit.build_report(shot_folder, tmp_path / "b", jobs=1)
    assert set(reads.values()) == {1}
    assert [e["impact_time_s"] for e in a["shots"]] == [e["impact_time_s"] for e in b["shots"]]
