"""ldvkit.align.window and align.process (issue 9): the common window covers the records, short records, the
"auto" rule's fallback, unreadable files keeping their identity, the stitching actually done (the signal-span
repetition cross-check: test_align_repetitions.py)."""
import json
import math

import numpy as np
import pytest

from ldvkit import align, stitch, synth
from ldvkit.io import read_folder
from ldvkit.records import FlagCode, ReasonCode
from ldvkit.shot import ShotSet, UnreadableFile


@pytest.fixture(scope="module")
def run():
    return synth.generate("R1", repetitions=3, particles=list(range(1, 7)), seed=41)


def _cut(shot, fraction):
    n = int(shot.n_samples * fraction)
    shot.replace_data(shot.time[:n], {k: v[:n] for k, v in shot.channels.items()}, dict(shot.units))


def _key(r):
    return r.particle, r.repetition


def test_one_short_record_among_long_ones(run):
    ss = run.shots.copy()
    by = {(s.meta.particle, s.meta.repetition): s for s in ss}
    _cut(by[(2, 1)], 0.4)            # covers ~0.6 ms of ~2 ms: less than half the median span -> rejected
    _cut(by[(4, 3)], 0.75)           # ~1.3 ms: shorter, kept, flagged, and the window ends with it
    P = align.process(ss)
    rec = {_key(r): r for r in P.records}
    short = rec[(2, 1)]
    assert short.status == "rejected" and short.reason_code is ReasonCode.SHORT_RECORD
    assert "less than 0.5 of the median span" in short.reason
    limited = rec[(4, 3)]
    assert limited.ok and limited.has_flag(FlagCode.SHORT_RECORD)
    assert sum(r.ok for r in P.records) == 17
    # the window: from the latest start to the earliest end among the kept shots, at the recorder's interval
    s43 = by[(4, 3)]
    end43 = (s43.time[-1] - limited.impact_time_s - run.experiment.ldv.delay_s)
    dt = s43.sample_interval
    assert end43 / 1.01 - dt <= P.t[-1] <= end43
    assert P.t[1] - P.t[0] == pytest.approx(dt)
    w = P.window
    assert w.rule == "records" and len(w.short_rejected) == 1 and len(w.short_flagged) == 1
    assert "rejected as short" in w.note and "limit it" in w.note
    assert P.options["window"]["t_window_s"] == [pytest.approx(w.t_window[0]), pytest.approx(w.t_window[1])]
    json.dumps(w.to_json())
    # every kept shot's stitched trace is finite over the whole window (the window is inside every record)
    m = stitch.stitch(P)
    assert np.isfinite(m.v[~m.missing]).all()
    # an explicit window: shots that do not cover it are rejected at the record's edge
    E = align.process(ss, t_window=(-0.1e-3, 1.5e-3))
    rec = {_key(r): r for r in E.records}
    assert rec[(2, 1)].reason_code is rec[(4, 3)].reason_code is ReasonCode.RECORD_EDGE     # ends at 1.3 ms
    assert sum(r.ok for r in E.records) == 16
    assert E.window.rule == "explicit" and E.t[-1] == pytest.approx(1.5e-3)


def test_window_follows_long_records():
    cfg = synth.SynthConfig(post_trigger_s=3e-3)
    r = synth.generate("AR1", repetitions=2, particles=[1, 2, 3], config=cfg, seed=5)
    P = align.process(r.shots)
    assert all(x.ok for x in P.records)
    assert P.t[0] < -0.15e-3 and 2.9e-3 < P.t[-1] < 3e-3


def test_unreadable_manifest_file_keeps_its_identity(tmp_path):
    r = synth.generate("R2", repetitions=2, particles=[1, 2, 3], seed=8)
    folder = synth.write_folder(r, tmp_path / "f")
    rows = (folder / "shots.csv").read_text().splitlines()
    bad = next(line for line in rows[1:] if line.split(",")[1:3] == ["2", "2"])
    name, v0 = bad.split(",")[0], float(bad.split(",")[3])
    (folder / name).write_text("this is not a shot\n1,2\n")
    ss = read_folder(folder)
    assert len(ss) == 5 and len(ss.errors) == 1
    e = ss.errors[0]
    assert isinstance(e, UnreadableFile) and (e.particle, e.repetition) == (2, 2)
    assert e.striker_velocity_m_s == pytest.approx(v0)
    P = align.process(ss)
    rec = P.records[-1]
    assert rec.file == name and rec.reason_code is ReasonCode.UNREADABLE and rec.reason.startswith("unreadable: ")
    j = rec.to_json()
    assert (j["particle"], j["repetition"]) == (2, 2) and j["striker_velocity_m_s"] == pytest.approx(v0)
    assert len(P.records) == 6 and len({x.file for x in P.records}) == 6         # one record per shot
    assert P.missing == {2: [2]}            # no ok shot there ...
    assert P.unrecorded == {}               # ... but it was recorded (rejected, not never recorded)
    assert P.repetitions == [1, 2] and P.particle_range == [1, 2, 3]


def test_missing_and_unrecorded_without_identity(run):
    ss = run.shots.copy()
    ss.shots = [s for s in ss.shots if s.meta.particle != 4]
    ss.errors = [("lost.csv", "no such file")]
    P = align.process(ss, xcorr_check=False)
    assert P.missing == P.unrecorded == {4: [1, 2, 3]}
    assert P.particles == [1, 2, 3, 5, 6] and P.records[-1].particle is None


def _no_v0(shot):
    """A shot whose v0 is neither stated nor estimable (its trigger's top clipped)."""
    shot.meta.striker_velocity_m_s = None
    trig = shot.channels["trigger"]
    shot.channels["trigger"] = np.minimum(trig, 0.8 * trig.max())
    return shot


def test_stitching_states_what_was_done(run):
    shots = [_no_v0(s.copy()) for s in run.shots if s.meta.particle <= 2]
    P = align.process(ShotSet(shots, run.experiment))
    assert P.stitching == "raw" and all(r.has_flag(FlagCode.V0_UNKNOWN) for r in P.records)
    with pytest.warns(UserWarning, match="unknown striker velocity"):
        m = stitch.stitch(P)
    assert m.stitching == "raw" and m.provenance["stitching"] == "raw" and m.provenance["n_rescaled"] == 0
    assert m.provenance["stitching_requested"] == "rescaled"
    known = align.process(ShotSet([s.copy() for s in run.shots if s.meta.particle <= 2], run.experiment))
    mk = stitch.stitch(known)
    assert known.stitching == "rescaled" and mk.stitching == "rescaled" and mk.provenance["n_rescaled"] == 6
    assert stitch.stitch(known, rescale=False).stitching == "raw"
    # one shot of unknown v0 among known ones: still a rescaled map, that shot listed
    mixed = [s.copy() for s in run.shots if s.meta.particle <= 2]
    _no_v0(mixed[0])
    with pytest.warns(UserWarning):
        mm = stitch.stitch(align.process(ShotSet(mixed, run.experiment)))
    assert mm.stitching == "rescaled" and mm.provenance["n_rescaled"] == 5
    assert len(mm.provenance["unrescaled_shots"]) == 1


def test_stitch_uses_the_processed_trace_and_recomputes_for_another_v0(run):
    P = align.process(run.shots)
    m = stitch.stitch(P)
    it = P.items[4]
    i_r = list(m.repetitions).index(it.record.repetition)
    i_p = list(m.particles).index(it.record.particle)
    assert np.array_equal(m.v[i_r, i_p], it.trace) and it.rescaled
    other = stitch.stitch(P, v0_nominal=0.9)       # another target: rebuilt from the source
    ts, amp, ok = align.hertz_scales(it.record.striker_velocity_m_s, 0.9)
    src = it.source
    ref = align.aligned_trace(src.ldv, src.t0, src.sample_interval, it.impact_time_s, P.t, delay_s=P.delay_s,
                              time_scale=ts, amplitude_scale=amp)
    assert np.array_equal(other.v[i_r, i_p], ref, equal_nan=True)
    # the aligned multi-channel shot is the unrescaled trace
    raw = stitch.stitch(P, rescale=False)
    assert np.allclose(raw.v[i_r, i_p], it.aligned.ldv, equal_nan=True)
    assert math.isclose(amp, 0.9 / it.record.striker_velocity_m_s)


def test_the_map_is_the_processed_traces_without_a_copy(run):
    P = align.process(run.shots)
    m = stitch.stitch(P)
    assert m.v is P.traces and P.items[0].trace.base is P.traces
    assert P.traces.shape == (len(P.repetitions), len(P.particle_range), P.t.size)
    assert stitch.stitch(P, v0_nominal=0.9).v is not P.traces


def test_pulse_not_reaching_the_far_particles_rejects_no_shot():
    """A 1 ms record on a 60-bead chain: the far particles never move within it (quantized records at
    their rest level, some exactly constant): every shot is kept, those flagged, none rejected."""
    cfg = synth.SynthConfig(post_trigger_s=1e-3)
    r = synth.generate("R2", repetitions=2, n_beads=60, config=cfg, seed=60)
    P = align.process(r.shots)
    assert [x.reason for x in P.records if not x.ok] == []
    far = [x for x in P.records if x.particle > 55]
    assert all(x.has_flag(FlagCode.AT_REST) or x.has_flag(FlagCode.NO_SIGNAL) for x in far)
    assert not any(x.has_flag(FlagCode.AT_REST) for x in P.records if x.particle <= 10)
    m = stitch.stitch(P)
    assert not m.missing.any() and np.nanmax(np.abs(m.v[:, -1])) < 1e-3 * np.nanmax(np.abs(m.v[:, 0]))


def test_auto_window_falls_back_when_no_record_covers_the_default():
    """Records of 50 us before and 1 ms after the trigger cannot hold -0.1..1.5 ms: the default
    ("auto") aligns them on the window they all cover and says so; an explicit window rejects them."""
    cfg = synth.SynthConfig(pre_trigger_s=5e-5, post_trigger_s=1e-3)
    run = synth.generate("AR2", repetitions=2, n_beads=6, config=cfg, seed=4)
    auto = align.process(run.shots, t_window="auto")         # the former default
    assert auto.options["window_fallback"] is True
    default = align.process(run.shots)                      # the records' span: the same window
    assert np.array_equal(default.t, auto.t) and default.window.rule == "records"
    assert len(auto.shots) == 12 and all(r["status"] == "ok" for r in auto.records)
    assert -5e-5 < auto.t[0] < 0 < auto.t[-1] < 1e-3
    fixed = align.process(run.shots, t_window=align.LEGACY_WINDOW)
    assert not fixed.shots and fixed.options["window_fallback"] is False
    assert all(r["reason"].startswith("trigger at the record's edge") for r in fixed.records)
    with pytest.raises(ValueError, match="t_window"):
        align.process(run.shots, t_window="largest")


def test_default_window_is_the_deprecated_name_of_the_legacy_window():
    with pytest.deprecated_call(match="LEGACY_WINDOW"):
        assert align.DEFAULT_WINDOW == align.LEGACY_WINDOW
