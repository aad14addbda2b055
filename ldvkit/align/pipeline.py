"""The alignment pipeline: :func:`process` turns raw shots into :class:`~ldvkit.align.Processed`.

For every input shot: impact detection and conversion with the per-shot checks (the first stage,
:mod:`.shot_checks`, in worker processes with ``jobs > 1``, or while a folder is read:
:class:`ReadPass`), duplicates, the common time window (:mod:`.window`), the Hertz-rescaled trace of
every ok shot on that window (computed once, here; the repetition cross-check and
:func:`ldvkit.stitch.stitch` use it), and the cross-check of each particle's repetitions
(:mod:`.repetitions`).  Every input ends as one :class:`~ldvkit.records.ShotRecord`.
"""
from __future__ import annotations

import inspect
import math

import numpy as np
from tqdm.auto import tqdm

from .._pool import process_pool
from ..records import ReasonCode, ShotRecord
from ..shot import ShotSet, UnreadableFile
from .bandlimited import INTERPOLATION
from .convert import aligned_trace, hertz_scales
from .impact import METHODS
from .memory import _Arena
from .processed import AlignedShot, Processed, WindowChoice
from .repetitions import _xcorr_check
from .shot_checks import _first_stage
from .v0 import estimate_v0
from .window import (LEGACY_WINDOW, SHORT_FLAG_FRACTION, SHORT_RECORD_FRACTION, WINDOW_RULES,
                     _short_of_legacy, choose_window, grid, window_rule)

__all__ = ["process", "ReadPass",
           # defined in the modules they moved to (issue 20), importable from here as before
           "AlignedShot", "Processed", "WindowChoice", "LEGACY_WINDOW", "WINDOW_RULES",
           "SHORT_RECORD_FRACTION", "SHORT_FLAG_FRACTION"]


# ---------------------------------------------------------------------------------------------------
# the pipeline
# ---------------------------------------------------------------------------------------------------
def process(shotset, *, method: str = "hertz", t_window="records", dt: float | None = None,
            tolerance_samples: float = 2.0, xcorr_check: bool = True, xcorr_span: str = "signal",
            progress: bool = False, jobs: int = 1, polarity: int | None = None, threshold: float | None = None,
            v0_nominal: float | None = None, v0_reference=None) -> Processed:
    """Find every shot's impact, convert the LDV channel to velocity and align the shots on one grid.

    Parameters
    ----------
    shotset : ShotSet or sequence of Shot
        The raw shots (own time axes, volts); ``shotset.experiment`` supplies the decoder scale, beam
        angle, ``delay_s`` and trigger polarity where a shot's metadata lacks them.  Never modified.
    method : {"hertz", "threshold"}
        Impact detection (:func:`~ldvkit.align.find_impact`).
    t_window : "records", (float, float), None or "auto", s
        Common grid range from the impact.  ``"records"`` (default; None is the same, except that
        with no ok shot None raises while "records" returns a Processed with an empty grid): the span every
        ok shot's record covers, from the latest start to the earliest end relative to each shot's
        impact (with room for its Hertz time rescaling); a record covering less than half of the
        median span is rejected (``ReasonCode.SHORT_RECORD``), one shorter than 0.9 of it is
        flagged.  ``(t0, t1)``: that window, explicitly (shots whose record does not hold it are
        rejected at the record's edge).  ``"auto"``: the former default, :data:`LEGACY_WINDOW`
        (-0.1..1.5 ms) falling back to the records' span when no record holds it.
        ``Processed.window`` says which window was used and why.
    dt : float, optional, s
        Grid step (default: the median sample interval of the ok shots: the recorder's).
    tolerance_samples : float, samples
        A shot whose cross-correlation lag against the median of its particle's other repetitions
        exceeds this is rejected (needs 3 or more ok repetitions; with 2 the disagreement is flagged).
        The traces are Hertz-rescaled to the nominal v0 before correlating, so v0 scatter does not
        count; on the synthetic default the lags are ~0.03 sample RMS.  The default, 2 samples, leaves
        room for what synthetic data lacks (a v0 known to ~0.5 %, i.e. ~1 sample of time scale at
        1 ms, dissipation) while catching gross misalignments.
    xcorr_check : bool
        Run that check.
    xcorr_span : {"signal", "all"}
        ``"signal"`` (default): compare only where the particle's median trace exceeds 5 noise sigma
        (from its first to its last such sample, 32 samples margin each side); a particle whose
        median never reaches 10 sigma is flagged "no signal to cross-check" and not compared.
        ``"all"``: the whole window (the former rule).
    progress : bool
        Show a tqdm bar over the shots.
    jobs : int
        Worker processes for impact detection and conversion (1: in this process).
    polarity : {1, -1}, optional
        Trigger polarity (default ``experiment.trigger.polarity``, else 1).
    threshold : float, optional, V
        Trigger level (see :func:`~ldvkit.align.find_impact`).
    v0_nominal : float, optional, m/s
        Nominal striker velocity the traces are Hertz-rescaled to (default
        ``experiment.striker.velocity_m_s``, else the mean of the shots' known v0).
    v0_reference : callable, optional
        ``v0_reference(particle, t_max)`` -> the model's peak speed (m/s) of that particle within
        ``t_max`` s of an impact at the nominal v0 (the report passes its simulation's).  Used only when
        shots without a stated v0 fall into several velocity groups: the group the LDV traces say was
        struck at the nominal anchors the scale (:func:`ldvkit.align.v0.estimate_v0`).

    Returns
    -------
    Processed

    Raises
    ------
    ValueError
        For an unknown method or window rule, a bad window or grid step, or when no shot is ok and
        the window comes from the records (no grid; the reasons are in the message).  With an
        explicit window and no ok shot, a Processed without shots is returned (its records say why).

    Notes
    -----
    The records' reason codes (:class:`~ldvkit.records.ReasonCode`): no particle number, outside
    the chain, missing channel, no impact, record edge, saturated (over-range +-inf samples, or a
    clipped flat top: 4 or more consecutive samples at the record's extreme value where the flanks'
    parabola rises more than 3 noise sigma above it), bad LDV signal (NaN samples), conversion, short record,
    duplicate, repetitions disagree (the reason names the compared span), and unreadable for
    ``shotset.errors`` (with the manifest's particle, repetition and v0 when known).  Flags (kept,
    not rejected; :class:`~ldvkit.records.FlagCode`): v0 unknown (stitched without Hertz rescaling),
    a poor Hertz fit, possible clipping, a short record, two repetitions disagreeing, no signal to
    cross-check, at rest (a constant LDV record: no motion recorded).
    """
    return _process(shotset, None, method=method, t_window=t_window, dt=dt, tolerance_samples=tolerance_samples,
                    xcorr_check=xcorr_check, xcorr_span=xcorr_span, progress=progress, jobs=jobs, polarity=polarity,
                    threshold=threshold, v0_nominal=v0_nominal, v0_reference=v0_reference)


#: :func:`process`'s keyword arguments and their defaults (:meth:`ReadPass.process` takes the same).
_DEFAULTS = {k: p.default for k, p in inspect.signature(process).parameters.items() if p.kind is p.KEYWORD_ONLY}


def _process(shotset, prepared, *, method, t_window, dt, tolerance_samples, xcorr_check, xcorr_span, progress, jobs,
             polarity, threshold, v0_nominal, v0_reference) -> Processed:
    """:func:`process`, stage by stage; `prepared`: a :class:`ReadPass` that ran the first stage already (or None)."""
    rule, t_window, need_grid = _check_arguments(method, t_window, dt, tolerance_samples, xcorr_span)
    shots, exp, folder, errors, ignored = _inputs(shotset)
    opts, v0_nominal = _stage_options(shots, exp, method=method, polarity=polarity, threshold=threshold,
                                      v0_nominal=v0_nominal, t_window=t_window, dt=dt)
    results, t_window, rule = _first_stages(shots, opts, rule, t_window, progress=progress, jobs=jobs,
                                            prepared=prepared)
    records = [r for r, _ in results]
    ok = _reject_duplicates(results)
    # shots without a stated striker velocity: estimated from their trigger peaks (ldvkit.align.v0)
    v0_estimate = estimate_v0([rec for rec, _ in ok], v0_nominal, reference=v0_reference)
    if not ok and (need_grid or rule == "records (fallback)" or not shots):
        _refuse_no_grid(records)
    if dt is None:
        dt = float(np.median([c.sample_interval for _, c in ok] if ok else [s.sample_interval for s in shots]))
    empty = not ok and t_window is None
    delay = opts["delay_s"]
    t_window, window, ok = choose_window(ok, rule, t_window, delay=delay, v0_nominal=v0_nominal,
                                         s_max=opts["time_scale_max"])
    t = np.zeros(0) if empty else grid(t_window, dt)
    records += _unreadable_records(errors)
    out = Processed([], records, t, exp, folder, {}, delay, ignored, v0_nominal, window,
                    exp.chain.n_beads if exp is not None else None)
    items, out.traces = _trace_cube(out, ok, t, delay, v0_nominal)
    for _, conv in results:                 # the last views of the kept samples: their arena is freed now
        if conv is not None:
            conv.velocity = None
    out.items = _cross_checked(items, t, xcorr_check, tolerance_samples, xcorr_span)
    out.options = dict(method=method, t_window=tuple(float(x) for x in t_window), dt=dt,
                       tolerance_samples=tolerance_samples, xcorr_check=xcorr_check, xcorr_span=xcorr_span,
                       polarity=opts["polarity"], threshold=threshold, delay_s=delay,
                       window_fallback=not empty and _short_of_legacy(rule, t_window), window=window.to_json(),
                       v0_nominal=v0_nominal, interpolation=INTERPOLATION, v0_estimate=v0_estimate.to_json())
    return out


# ---------------------------------------------------------------------------------------------------
# the stages
# ---------------------------------------------------------------------------------------------------
def _check_arguments(method, t_window, dt, tolerance_samples, xcorr_span):
    """Refuse bad options before any shot is looked at; ``(rule, t_window, need_grid)`` (:func:`.window.window_rule`)."""
    if method not in METHODS:
        raise ValueError(f"Unknown method: {method!r}; use one of {list(METHODS)}")
    rule, t_window, need_grid = window_rule(t_window)
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: expected a positive grid step in s")
    if not tolerance_samples > 0:
        raise ValueError(f"tolerance_samples = {tolerance_samples!r}: expected > 0")
    if xcorr_span not in ("signal", "all"):
        raise ValueError(f"xcorr_span = {xcorr_span!r}: expected 'signal' or 'all'")
    return rule, t_window, need_grid


def _inputs(shotset):
    """``(shots, experiment, folder, unreadable files, ignored files)`` of a ShotSet or a plain list of shots."""
    if isinstance(shotset, ShotSet):
        return (list(shotset.shots), shotset.experiment, shotset.folder,
                [UnreadableFile.of(e) for e in shotset.errors], list(shotset.ignored_files))
    return list(shotset), None, None, [], []


def _stage_options(shots, exp, *, method, polarity, threshold, v0_nominal, t_window, dt):
    """``(opts, v0_nominal)``: what the first stage of every shot needs, and the nominal v0 (m/s).

    ``opts``: method, trigger polarity and threshold, decoder delay (s), the window (s, None for the records'
    span), the largest Hertz time scale of the shots (room a window needs in each record), the experiment and
    the coarsest grid step possible (s; how far the interpolation kernel reaches into a record).
    """
    if polarity is None:
        polarity = exp.trigger.polarity if exp is not None else 1
    delay = float(exp.ldv.delay_s) if exp is not None else 0.0
    v0s = [s.meta.striker_velocity_m_s for s in shots if s.meta.striker_velocity_m_s]
    v0s = [v for v in v0s if math.isfinite(v) and v > 0]
    if v0_nominal is None:
        if exp is not None:
            v0_nominal = float(exp.striker.velocity_m_s)
        elif v0s:
            v0_nominal = float(np.mean(v0s))
    s_max = max([1.0] + [hertz_scales(v, v0_nominal)[0] for v in v0s])
    if len(v0s) < len(shots):
        # some v0 will be estimated (ldvkit.align.v0): room for shots down to half the nominal
        s_max = max(s_max, 2.0 ** 0.2)
    # the coarsest grid step possible (dt, else the median of the shots' intervals): how far the
    # interpolation kernel reaches into a record (the part of a released record kept, _kept_range)
    steps = [s.sample_interval for s in shots if s.n_samples > 1]
    grid_dt_max = float(dt) if dt is not None else float(max(steps, default=0.0))
    opts = dict(method=method, polarity=polarity, threshold=threshold, delay_s=delay, t_window=t_window,
                time_scale_max=s_max, experiment=exp, grid_dt_max=grid_dt_max)
    return opts, v0_nominal


def _first_stages(shots, opts, rule, t_window, *, progress, jobs, prepared=None):
    """Every shot's first stage, ``(results, t_window, rule)``: the ``(record, conversion)`` pairs, and the window
    and rule after the "auto" rule's fallback (no record covers the legacy window: the records' span)."""
    results = prepared._results_for(shots, opts) if prepared is not None else None
    if results is None:
        results = _run_first_stage(shots, opts, progress=progress, jobs=jobs)
    if (rule == "auto" and not any(r.ok for r, _ in results)
            and any(r.reason_code is ReasonCode.RECORD_EDGE for r, _ in results)):
        # no record covers the legacy window: align on the largest window every shot covers
        retry = _run_first_stage(shots, {**opts, "t_window": None}, progress=progress, jobs=jobs)
        if any(r.ok for r, _ in retry):
            results, t_window, rule = retry, None, "records (fallback)"
    return results, t_window, rule


def _reject_duplicates(results) -> list:
    """The first ok shot of a (particle, repetition) wins, the others are rejected; the ok ``(record, conversion)``."""
    seen = {}
    for rec, conv in results:
        if not rec.ok:
            continue
        key = (rec.particle, rec.repetition)
        if key in seen:
            rec.reject(ReasonCode.DUPLICATE, f"duplicate of particle {key[0]} repetition {key[1]} "
                                             f"(also given by {seen[key]})")
        else:
            seen[key] = rec.file
    return [(rec, conv) for rec, conv in results if rec.ok]


def _refuse_no_grid(records):
    """No ok shot and no window to put an empty grid on: the error, with the first reasons."""
    lines = "; ".join(f"{r.file}: {r.reason}" for r in records[:10])
    raise ValueError(f"no shot could be aligned ({len(records)} shots) and t_window=None leaves no grid: {lines}")


def _unreadable_records(errors) -> list:
    """One rejected record per unreadable file, with the identity the manifest gives it."""
    out = []
    for e in errors:
        rec = ShotRecord(e.file, e.particle, e.repetition, striker_velocity_m_s=e.striker_velocity_m_s,
                         notes=getattr(e, "notes", None))
        out.append(rec.reject(ReasonCode.UNREADABLE, f"unreadable: {e.reason}"))
    return out


def _trace_cube(out, ok, t, delay, v0_nominal):
    """The Hertz-rescaled trace of every ok shot, once, written into one (repetition, particle, time) array over
    the inventory of `out` (stitch hands it on as the map's v without a copy): ``(items, cube)``."""
    p_index = {p: i for i, p in enumerate(out.particle_range)}
    r_index = {r: i for i, r in enumerate(out.repetitions)}
    # (np.empty: a cell's pages are first touched when its trace is written; cells without an ok shot
    # are set to NaN after)
    cube = np.empty((len(r_index), len(p_index), t.size))
    filled = np.zeros(cube.shape[:2], dtype=bool)
    items = []
    for rec, conv in ok:
        ts, amp, rescaled = hertz_scales(rec.v0_m_s, v0_nominal)
        cell = (r_index[rec.repetition], p_index[rec.particle])
        row = cube[cell]
        ldv, t0, step, first = conv.samples()      # transient: one converted record at a time
        row[:] = aligned_trace(ldv, t0, step, rec.impact_time_s, t, delay_s=delay, time_scale=ts,
                               amplitude_scale=amp, first_sample=first)
        del ldv
        conv.velocity = None
        filled[cell] = True
        items.append(AlignedShot(rec, conv, row, t, delay, ts, amp, rescaled))
    cube[~filled] = np.nan
    return items, cube


def _cross_checked(items, t, xcorr_check, tolerance_samples, xcorr_span) -> list:
    """The repetition cross-check (:mod:`.repetitions`); the items still ok (a rejected one's cell of the
    inventory is emptied)."""
    if xcorr_check:
        _xcorr_check(items, t, tolerance_samples, xcorr_span)
    for it in items:
        if not it.record.ok:
            it.trace[:] = np.nan            # a rejected shot leaves its cell of the inventory empty
    return [it for it in items if it.record.ok]


# ---------------------------------------------------------------------------------------------------
# the first stage of every shot: here, in worker processes, or while a folder is read
# ---------------------------------------------------------------------------------------------------
#: Shots per task of the first stage's worker processes, at most.
_CHUNK_SHOTS = 16


def _chunk_first_stage(args):
    shots, opts = args
    out = []
    for s in shots:
        rec, conv = _first_stage(s, opts, keep=np.array)      # (an own array: a view would pickle its base)
        if conv is not None:
            conv.raw = None                 # not sent back: the parent holds the raw shot
        out.append((rec, conv))
    return out


def _run_first_stage(shots, opts, *, progress, jobs):
    jobs = int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs = {jobs}: expected >= 1")
    bar = None
    if progress:
        bar = tqdm(total=len(shots), desc="align", unit="shot")
    out = []
    arena = _Arena.for_shots(shots)
    keep = None if arena is None else arena.put
    try:
        if jobs == 1 or len(shots) < 2 * jobs:
            for s in shots:
                out.append(_first_stage(s, opts, keep))
                if bar is not None:
                    bar.update(1)
        else:
            # chunks of at most _CHUNK_SHOTS: what comes back (each ok shot's kept samples) is copied into
            # the arena chunk by chunk, so few records are in flight at once
            size = max(1, min(len(shots) // (4 * jobs), _CHUNK_SHOTS))
            chunks = [(shots[i:i + size], opts) for i in range(0, len(shots), size)]
            with process_pool(jobs, fork=False) as ex:
                for res in ex.map(_chunk_first_stage, chunks):
                    for rec, conv in res:
                        if conv is not None:
                            conv.raw = shots[len(out)]
                            if conv.velocity is not None and keep is not None:
                                conv.velocity = keep(conv.velocity)   # the array that came back is dropped
                        out.append((rec, conv))
                    if bar is not None:
                        bar.update(len(res))
    finally:
        if bar is not None:
            bar.close()
    return out



#: The first-stage options a :class:`ReadPass` must share with :func:`process` (with the records' window, the
#: others do not enter the first stage).
_PASS_KEYS = ("method", "polarity", "threshold", "delay_s", "t_window")


class ReadPass:
    """The first stage of :func:`process` run while a folder is read, so that each shot file is read once.

    :func:`ldvkit.io.read_folder` calls the pass with every shot it has just read (``on_shot=``), while its
    samples are in memory: impact detection, the per-shot checks and the conversion run there, and an ok
    shot keeps its converted LDV samples (one buffer for all, as for a lazily read folder) until its trace is
    on the common grid.  :meth:`process` then finishes :func:`process` without reading any file again::

        stage = align.ReadPass()
        shotset = io.read_folder(folder, lazy=True, on_shot=stage)
        processed = stage.process(shotset)          # == align.process(shotset), no file read again

    ``ldvkit report`` does this.  The result is the same as :func:`process` of the lazily read folder.  The
    pass applies to the window rule that needs nothing of the other shots, the records' span (the default):
    with an explicit window or ``"auto"`` (they need every shot's striker velocity and sample interval
    before the first one's edges can be checked), with other method, polarity or threshold than the pass
    ran with, for shots the pass did not see, or on a second call, :meth:`process` runs :func:`process`
    itself (a lazily read folder's files are then read again).  ``jobs`` does not apply to the first stage
    run here (it runs as the folder is read, in this process).

    Parameters
    ----------
    method, polarity, threshold
        As for :func:`process` (polarity default: ``experiment.trigger.polarity``).
    """

    def __init__(self, *, method: str = "hertz", polarity: int | None = None, threshold: float | None = None):
        if method not in METHODS:
            raise ValueError(f"Unknown method: {method!r}; use one of {list(METHODS)}")
        self.method, self.polarity, self.threshold = method, polarity, threshold
        self._opts = None
        self._results: dict | None = {}
        self._arena = _Arena.growing()

    def __call__(self, shot, experiment=None) -> None:
        """The first stage of one shot whose samples are in memory (its reader releases it after)."""
        if self._results is None:
            raise RuntimeError("ReadPass: process() already ran; a new folder read needs a new pass")
        if self._opts is None:
            self._opts = _stage_options([], experiment, method=self.method, polarity=self.polarity,
                                        threshold=self.threshold, v0_nominal=None, t_window=None, dt=None)[0]
        elif self._opts["experiment"] is not experiment:
            raise ValueError("ReadPass: shots of two experiments; use one pass per folder read")
        self._results[id(shot)] = (shot, *_first_stage(shot, self._opts, self._arena.put, releasing=True))

    def __len__(self) -> int:
        return len(self._results or {})

    def process(self, shotset, **kwargs) -> Processed:
        """:func:`process` of `shotset` (the same keyword arguments), with the first stages run as it was read."""
        unknown = set(kwargs) - set(_DEFAULTS)
        if unknown:
            raise TypeError(f"ReadPass.process() got unexpected keyword argument(s) {sorted(unknown)}")
        return _process(shotset, self, **{**_DEFAULTS, **kwargs})

    def _results_for(self, shots, opts):
        """The first stages of `shots` when this pass ran them with `opts` (then the pass is spent), else None."""
        res, self._results, self._arena = self._results, None, None
        if not res or self._opts is None or opts["experiment"] is not self._opts["experiment"]:
            return None
        if any(opts[k] != self._opts[k] for k in _PASS_KEYS):
            return None
        got = [res.get(id(s)) for s in shots]
        if any(g is None or g[0] is not s for g, s in zip(got, shots)):
            return None
        return [(rec, conv) for _, rec, conv in got]
