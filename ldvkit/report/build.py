"""Build the report of a shot folder: HTML page, summary.json, stitched.h5 and figures.

:func:`build_report` (also ``ldvkit.build_report``) only sequences the stages; each lives in its
own module:

====================  ==========================================================================
read                  :func:`ldvkit.io.read_folder` (experiment.toml, manifest, shot files)
align                 :func:`ldvkit.align.process` (impact moments, velocity, quality control)
stitch                :func:`ldvkit.stitch.stitch` (the surface map, Hertz-rescaled or raw)
analyse               :mod:`ldvkit.report.quantities` (which analyses run, on which particles, notes)
                      and :func:`~ldvkit.report.quantities.simulate_chain` (the bundled simulator)
figures               :mod:`ldvkit.report.tasks` (what each figure shows, captions) rendered by
                      :func:`ldvkit.report.figures.render_all`
write                 :mod:`ldvkit.report.summary` (the summary.json contract), :mod:`.page` (HTML),
                      :func:`ldvkit.io.hdf5.save_map`; staged in a temporary sibling of OUT and
                      swapped in at the end (:mod:`ldvkit.report.outdir`). FOLDER is only read.
====================  ==========================================================================
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import time
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import align, analysis, io
from .. import stitch as _stitch
from .._deprecation import module_getattr
from .._files import staged_output
from .._pool import process_pool
from .._version import __version__
from ..io import hdf5
from ..defaults import DPI
from .checks import run_checks
from .outdir import check_out
from .page import render_page
from .quantities import (Quantities, choose_runs, compute_quantities, energy_window, longest_run,
                         pick_overlay_particles, pick_triplet, report_fit, sim_on_grid, simulate_chain)
from .summary import build_summary, json_safe, time_window, write_json

__all__ = ["build_report", "check_folder", "FolderAnalysis", "default_jobs", "parse_window",
           # re-exported from the modules they moved to (issue 13), for existing callers
           "Quantities", "compute_quantities", "choose_runs", "longest_run", "energy_window", "simulate_chain",
           "pick_triplet", "pick_overlay_particles"]

# the old private name of sim_on_grid (tests and scripts used it)
__getattr__ = module_getattr(__name__, {"_sim_on_grid": ("ldvkit.report.quantities.sim_on_grid", lambda: sim_on_grid)})


def default_jobs() -> int:
    """Worker processes used when ``jobs`` is None: the CPUs available to this process, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                 # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def parse_window(text):
    """``"T0,T1"`` (seconds after the impact) -> ``(T0, T1)``; None, ``"records"`` and ``"auto"`` (the rules
    of :func:`ldvkit.align.process`) pass through.

    Raises
    ------
    ValueError
        Not two numbers separated by a comma, not finite, or ``T0 >= T1``.
    """
    if text is None or text in ("records", "auto"):
        return text                   # align.process's named rules
    if isinstance(text, (tuple, list)):
        parts = list(text)
    else:
        parts = str(text).split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        t0, t1 = float(parts[0]), float(parts[1])
    except (TypeError, ValueError):
        raise ValueError(f"--window {text!r}: expected T0,T1 in seconds after the impact, e.g. -1e-4,4e-3") \
            from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
        raise ValueError(f"--window {text!r}: expected finite T0 < T1 (seconds after the impact)")
    return t0, t1


def build_report(folder, out, *, compare_sim: bool | None = None, rescale: bool = True, method: str = "hertz",
                 t_window=None, jobs: int | None = None, progress: bool = False, dpi: float = DPI,
                 min_ok: float | None = None, formats=("png",), fit: str | None = None) -> dict:
    """Build the report of a shot folder.

    Parameters
    ----------
    folder : path
        The shot folder (``experiment.toml``, optional ``shots.csv``, shot files); only read.
    out : path
        Output folder: ``report.html``, ``summary.json``, ``stitched.h5``, ``figures/*.png``.
        Refused inside FOLDER (or containing it); an existing report there is replaced atomically.
    compare_sim : bool, optional
        Overlay the bundled simulator's prediction for the described chain (default: on when the
        chain in experiment.toml can be built as a :class:`sim.Chain`).
    rescale : bool
        Hertz-rescale each shot to the nominal impact velocity before stitching (DESIGN.md).
    method : str
        Impact-detection method passed to :func:`ldvkit.align.process`.
    t_window : (float, float) or str, optional, s
        The common time window (seconds after the impact; ``"T0,T1"`` is accepted), or a rule name
        (``"records"``, ``"auto"``), passed to :func:`ldvkit.align.process`; default (None) its default
        rule, the span every ok shot's record covers. The window used and why is stated in
        the page and in summary.json ``time_window_s``.
    jobs : int, optional
        Worker processes for the simulation and figures, and for the alignment's first stage with an explicit
        window (with the default window rule it runs in this process as each file is read, each file read once:
        :class:`ldvkit.align.ReadPass`); 1: all in this process; default :func:`default_jobs`, the available CPUs
        up to 4.
    progress : bool
        Progress bars (tqdm) while shots are read and processed; off by default from Python (a notebook
        cell stays clean), on in ``ldvkit report`` unless ``--quiet``.
    dpi : float
        PNG resolution.
    min_ok : float, optional
        Fraction of ok shots below which the ``most_rejected`` check is an error (default
        ``[checks] min_ok`` of experiment.toml, else 0.5).
    formats : sequence of str
        Figure files written to ``OUT/figures``: ``"png"`` (always; the page embeds it), ``"svg"``, ``"pdf"``
        (vector figures for a paper; :data:`ldvkit.report.figures.FORMATS`).
    fit : str, optional
        A law of :mod:`ldvkit.fit` (or ``"all"``): fit it to this folder and add its section (budget figure and
        table; OUT/fit.json); the measured-vs-model figures then show the fitted model beside the lossless one.

    Returns
    -------
    dict
        The summary, as written to ``OUT/summary.json`` (:mod:`ldvkit.report.summary`).

    Raises
    ------
    ValueError
        Unsafe OUT; no shot could be read; every shot rejected (the message says why); a bad window.
    OSError
        FOLDER missing or unreadable.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = _build(folder, out, compare_sim=compare_sim, rescale=rescale, method=method,
                         t_window=parse_window(t_window), jobs=jobs, progress=progress, dpi=dpi, caught=caught,
                         min_ok=min_ok, formats=tuple(formats), fit=fit)
    return summary


def _warning_lines(caught) -> list[str]:
    seen, out = set(), []
    for w in caught:
        if issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
            continue          # library housekeeping, not about the data
        line = f"{w.category.__name__}: {w.message}"
        if line not in seen:
            seen.add(line)
            out.append(line)
    return out


def _sim_args(experiment, shotset, compare_sim, folder, notes):
    """Arguments of :func:`simulate_chain` for the described chain, or None (with a note) when it cannot be
    simulated. The model runs whether or not it is shown (``compare_sim``): the physics checks compare
    the measurement with it (:mod:`ldvkit.report.checks`)."""
    try:
        sim_chain = experiment.chain.to_sim()
    except (ValueError, ImportError) as e:
        if compare_sim:
            raise ValueError(f"--compare-sim: the chain in {folder}/experiment.toml cannot be simulated: {e}") from e
        notes.append(f"simulation comparison and model checks skipped: the chain cannot be simulated ({e})")
        return None
    # long enough for every record after its impact, at the shots' sample rate
    fs = float(np.median([s.sample_rate for s in shotset.shots]))
    t_end = max(s.duration for s in shotset.shots)          # (a released shot answers without reading)
    return sim_chain, experiment.striker.radius_m, experiment.striker.velocity_m_s, t_end, fs


@dataclass
class FolderAnalysis:
    """Everything a report shows, before its figures and files: the stages read, align, stitch, analyse,
    simulate and check (:func:`check_folder` returns it; :func:`build_report` draws and writes it).

    Attributes
    ----------
    shotset, processed, smap
        What was read, aligned and stitched.
    entries : list of dict
        summary.json ``shots``.
    window : dict
        summary.json ``time_window_s``.
    meas, sim_q : Quantities
        The measured map's analysis and the simulation's (None when not shown or not possible).
    sim_map : SurfaceMap or None
        The simulation on the measured grid (None when not shown).
    checks : list of ldvkit.report.checks.Check
    notes : list of str
    timings : dict
    """

    shotset: object
    processed: object
    entries: list
    window: dict
    smap: object
    meas: object
    sim_map: object
    sim_q: object
    checks: list
    notes: list
    timings: dict


def check_folder(folder, *, rescale: bool = True, method: str = "hertz", t_window=None, jobs: int = 1,
                 progress: bool = False, min_ok: float | None = None) -> FolderAnalysis:
    """Read, align, stitch and analyse a shot folder and run the physics checks, without figures or files.

    The same stages as :func:`build_report` (which calls this), in a second or two on a small folder: what to
    run first on a folder of new exports. ``[c.to_json() for c in check_folder(F).checks]`` is the report's
    summary.json ``checks``.

    Raises
    ------
    ValueError
        No shot could be read, or none is usable (the message groups the reasons and adds the checks'
        diagnosis: trigger polarity, swapped channels, unused experiment.toml tables); a bad window.
    OSError
        FOLDER missing or unreadable.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"shot folder {folder} does not exist or is not a directory")
    return _analyse(folder, compare_sim=None, rescale=rescale, method=method, t_window=parse_window(t_window),
                    jobs=int(jobs), progress=progress, min_ok=min_ok, executor=None)


def _read(folder, *, t_window, progress, timings, method="hertz"):
    """``(shotset, stage)``: the folder read lazily (no more than one raw record held at a time, issue 9), each
    file once: with the default window rule the alignment's first stage runs on each shot as it is read
    (`stage`, an :class:`ldvkit.align.ReadPass`; it keeps only each ok shot's converted LDV samples until its
    trace is on the common grid).  With an explicit window (``--window``) the first stage needs every shot's
    striker velocity and sample interval first: `stage` is None and :func:`ldvkit.align.process` reads each
    file a second time."""
    t0 = time.perf_counter()
    stage = align.ReadPass(method=method) if t_window in (None, "records") else None
    shotset = io.read_folder(folder, progress=progress, lazy=True, on_shot=stage)
    timings["read_s"] = time.perf_counter() - t0
    if len(shotset.shots) == 0:
        why = Counter(getattr(shotset, "ignored_reasons", {}).values()).most_common(1)
        ignored = f"; {why[0][1]} of them: {why[0][0]}" if why and not shotset.errors else ""
        errors = f": {_grouped_errors(shotset.errors)}" if shotset.errors else ""
        raise ValueError(f"{folder}: no shot could be read ({len(shotset.ignored_files)} files ignored{ignored})"
                         f"{errors}" + _diagnosis(shotset.experiment, shotset, []))
    _check_window(t_window, shotset, folder)
    return shotset, stage


def _analyse(folder, *, compare_sim, rescale, method, t_window, jobs, progress, min_ok, executor,
             shotset=None, stage=None, timings=None) -> FolderAnalysis:
    """The report's stages up to the checks (`executor`: a pool already running the simulation's future, or
    None to simulate here; `shotset` and `stage`: what :func:`_read` returned, or None to read here)."""
    timings = {} if timings is None else timings
    if shotset is None:
        shotset, stage = _read(folder, t_window=t_window, progress=progress, timings=timings, method=method)
    experiment = shotset.experiment
    notes = []
    sim_args = _sim_args(experiment, shotset, compare_sim, folder, notes)
    sim_future = executor.submit(simulate_chain, *sim_args) if executor is not None and sim_args is not None else None
    model = _Model(sim_args, sim_future)
    # align
    t0 = time.perf_counter()
    align_kw = {} if t_window is None else {"t_window": t_window}
    processed = (align.process if stage is None else stage.process)(
        shotset, method=method, progress=progress, jobs=jobs, v0_reference=model.peak if sim_args is not None else None,
        **align_kw)
    stage = None
    entries = [r.to_json() for r in processed.records]          # the shot table: summary.json "shots"
    window = time_window(processed, t_window)
    # every report states the window it used and why (issue 9), first among the notes
    how = "chosen with --window" if window["rule"] == "explicit" else f"default window rule ({window['rule']})"
    notes.append(f"time window {how}: {window['reason']}")
    timings["align_s"] = time.perf_counter() - t0
    if not any(e["status"] == "ok" for e in entries):
        raise ValueError(f"{folder}: no usable shot: {_grouped_errors(processed.records)}"
                         + _diagnosis(experiment, shotset, processed.records))

    # stitch
    t0 = time.perf_counter()
    smap = _stitch.stitch(processed, experiment, rescale=rescale)
    timings["stitch_s"] = time.perf_counter() - t0

    # analyse
    t0 = time.perf_counter()
    meas = compute_quantities(smap, what="measured")
    timings["analysis_s"] = time.perf_counter() - t0
    notes += meas.notes
    sim_map = sim_q = model_track = sim_full = None
    if sim_args is not None:
        t0 = time.perf_counter()
        try:
            sim_full = model.result()
        except ValueError as e:         # a chain the simulator refuses (e.g. contacts too stiff for its step)
            if compare_sim:
                raise ValueError(f"--compare-sim: the chain in {folder}/experiment.toml cannot be simulated: "
                                 f"{e}") from e
            notes.append(f"simulation comparison and model checks skipped: the simulation failed ({e})")
    sim_future = model = None
    if sim_full is not None:
        # the same particles as measured (the chain may be longer than the measured stretch)
        span = (int(smap.particles[0]), int(smap.particles[-1]))
        sim_map = sim_on_grid(sim_full, smap.t)
        del sim_full                      # (and the future's reference) only the map on the grid is kept
        model_track = _model_track(sim_map)
        if (int(sim_map.particles[0]), int(sim_map.particles[-1])) != span:
            sim_map = sim_map.select(particles=span)     # (a copy: only when the chain is longer)
        timings["simulate_wait_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        sim_q = compute_quantities(sim_map, what="simulation", runs=meas.runs)
        timings["sim_analysis_s"] = time.perf_counter() - t0
    checks = run_checks(experiment=experiment, shotset=shotset, records=processed.records, meas=meas,
                        model=sim_q, model_track=model_track, v0_nominal=smap.v0_nominal,
                        sample_interval=processed.options.get("dt"), min_ok=min_ok)
    if compare_sim is not None and not compare_sim:
        sim_map = sim_q = None            # modelled for the checks only, not shown
    elif sim_q is not None:
        notes += sim_q.notes
    return FolderAnalysis(shotset, processed, entries, window, smap, meas, sim_map, sim_q, checks, notes, timings)


def _build(folder, out, *, compare_sim, rescale, method, t_window, jobs, progress, dpi, caught, min_ok=None,
           formats=("png",), fit=None):
    t_start = time.perf_counter()
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"shot folder {folder} does not exist or is not a directory")
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    # lazy: matplotlib (~0.6 s) loads here, once the report's clock runs, not when the command starts (issue 21)
    from . import figures as _figs
    from .tasks import early_tasks, late_tasks, trim_spectra
    bad = [f for f in formats if f not in _figs.FORMATS]
    if bad:
        raise ValueError(f"figure format(s) {bad}: use {', '.join(_figs.FORMATS)}")
    out_r = check_out(folder, out)
    timings = {}
    shotset, stage = _read(folder, t_window=t_window, progress=progress, timings=timings, method=method)
    executor = None
    if jobs > 1:
        # one pool for the simulation (its first run compiles the kernel: start it now) and the figures
        _figs.warm_up()
        executor = process_pool(jobs)
    try:
        fa = _analyse(folder, compare_sim=compare_sim, rescale=rescale, method=method, t_window=t_window, jobs=jobs,
                      progress=progress, min_ok=min_ok, executor=executor, shotset=shotset, stage=stage,
                      timings=timings)
        stage = None
        experiment, processed, entries, window = shotset.experiment, fa.processed, fa.entries, fa.window
        smap, meas, sim_map, sim_q, checks, notes = fa.smap, fa.meas, fa.sim_map, fa.sim_q, fa.checks, fa.notes
        del fa

        fit_part = None
        if fit is not None:                   # --fit LAW (issue 18): ldvkit.fit on this folder
            t0 = time.perf_counter()
            fit_part = report_fit(folder, fit, smap, jobs=jobs)
            timings["fit_s"] = time.perf_counter() - t0

        # figures
        t0 = time.perf_counter()
        trim_spectra(meas, sim_q)             # only the spectrum rows the figures show are kept
        tasks = early_tasks(entries, smap) + late_tasks(smap, meas, sim_map, sim_q, fit=fit_part)
        vector = {}
        pngs = _figs.render_all(tasks, jobs=jobs, dpi=dpi, progress=progress, executor=executor, formats=formats,
                                vector=vector)
        timings["figures_s"] = time.perf_counter() - t0

        # write
        with staged_output(out_r) as staged:
            (staged / "figures").mkdir()
            for task in tasks:
                (staged / "figures" / f"{task.name}.png").write_bytes(pngs[task.name])
                for fmt, data in vector.get(task.name, {}).items():
                    (staged / "figures" / f"{task.name}.{fmt}").write_bytes(data)
            options = {"compare_sim": sim_map is not None, "rescale": bool(rescale), "method": method, "jobs": jobs,
                       "dpi": dpi, "t_window": list(t_window) if isinstance(t_window, tuple) else t_window,
                       "formats": ["png"] + [f for f in formats if f != "png"]}
            command = " ".join(["ldvkit report", shlex.quote(str(folder)), "-o", shlex.quote(str(out))]
                               + ([] if sim_map is not None else ["--no-compare-sim"]) + ([] if rescale else ["--raw"])
                               + ([] if method == "hertz" else ["--method", shlex.quote(method)])
                               + ([] if not isinstance(t_window, tuple)
                                  else [f"--window={t_window[0]!r},{t_window[1]!r}"]))
            provenance = {"source_folder": str(folder.resolve()), "command": command, "ldvkit_version": __version__,
                          "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                          "python": _machine(), "options": options}
            hdf5.save_map(smap, staged / "stitched.h5", provenance=provenance)
            summary = build_summary(version=__version__, shotset=shotset, processed=processed, entries=entries,
                                    smap=smap, meas=meas, sim_map=sim_map, sim_q=sim_q, options=options, notes=notes,
                                    provenance=provenance, window=window)
            summary["checks"] = [c.to_json() for c in checks]
            summary["warnings"] = _warning_lines(caught)
            if fit_part is not None:
                summary["fit"] = fit_part["summary"]
                write_json(fit_part["doc"], staged / "fit.json")
            timings["total_s"] = time.perf_counter() - t_start
            summary["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
            write_json(summary, staged / "summary.json")
            page = render_page(summary, tasks, pngs, experiment, shotset, smap, meas, sim_q, processed,
                               fit=None if fit_part is None else fit_part["doc"])
            (staged / "report.html").write_text(page, encoding="utf-8")
    finally:
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    return json_safe(summary)


class _Model:
    """The simulation of the described chain at the nominal v0, run once when first needed (or the pool's
    future of it): its map for the report, and :meth:`peak` for :func:`ldvkit.align.process`'s
    ``v0_reference``."""

    def __init__(self, sim_args, future=None):
        self._args, self._future, self._map, self._error = sim_args, future, None, None

    def result(self):
        if self._map is None and self._error is None:
            try:
                self._map = self._future.result() if self._future is not None else simulate_chain(*self._args)
            except ValueError as e:
                self._error = e
            self._future = None
        if self._error is not None:
            raise self._error
        return self._map

    def peak(self, particle, t_max):
        """The model's largest speed (m/s) of `particle` within `t_max` s of the impact (None: not known)."""
        try:
            m = self.result()
        except ValueError:
            return None
        i = np.flatnonzero(m.particles == particle)
        if i.size == 0:
            return None
        v = np.abs(m.v[0, i[0], (m.t >= 0) & (m.t <= t_max)])
        return float(v.max()) if v.size else None


def _check_window(t_window, shotset, folder):
    """Refuse an explicit window the records cannot hold, before any shot is aligned: the impact lies near each
    record's trigger instant (t = 0 of its own axis), so the window must lie inside what the records cover
    around it (5 % of the longest record's span of slack, for the trigger's lag behind the impact)."""
    if not isinstance(t_window, tuple) or not shotset.shots:
        return
    lo = min(s.t0 for s in shotset.shots)
    hi = max(s.t_last for s in shotset.shots)
    slack = 0.05 * max(s.duration for s in shotset.shots)
    if t_window[0] < lo - slack or t_window[1] > hi + slack:
        raise ValueError(f"--window {t_window[0]:.6g},{t_window[1]:.6g} s does not fit the records of {folder}: they "
                         f"cover at most {lo * 1e3:.4g}..{hi * 1e3:.4g} ms around their trigger (the impact); choose a window "
                         f"inside it, or leave --window out to use the span every record covers")


def _grouped_errors(errors, limit: int = 3) -> str:
    """``(file, reason)`` pairs as one line per cause: the reason with its file names taken out, counted
    (``"all 170 files: trigger channel 'CH2' ... not in the file; channels are ['1', '2']"``)."""
    groups: dict = {}
    for e in errors:
        file, reason = (e.file, e.reason) if hasattr(e, "reason") else (e[0], e[1])
        text = str(reason)
        for name in {str(file), str(file).split("#")[0], *str(file).split("+")}:
            text = text.replace(f"{name}: ", "")
        code = getattr(e, "reason_code", None)
        # a rejection's text carries its numbers (peaks, lags): one group per reason code, one example
        key = str(code) if code is not None and code.name != "UNREADABLE" else text
        groups.setdefault(key, []).append((file, text))
    n = len(errors)
    lines = []
    for key, items in sorted(groups.items(), key=lambda kv: -len(kv[1]))[:limit]:
        who = (f"all {n} shots" if len(items) == n and n > 1 else f"{len(items)} of {n} shots" if n > 1
               else str(items[0][0]))
        if key == items[0][1]:
            lines.append(f"{who}: {key}" + (f" (e.g. {items[0][0]})" if len(items) > 1 else ""))
        else:
            lines.append(f"{who}: {key} (e.g. {items[0][0]}: {items[0][1]})")
    if len(groups) > limit:
        lines.append(f"{len(groups) - limit} other reason(s)")
    return "; ".join(lines)


def _diagnosis(experiment, shotset, records) -> str:
    """The physics checks that need no map (trigger polarity, swapped channels, unused tables), as text to add
    to a failure's message."""
    found = run_checks(experiment=experiment, shotset=shotset, records=records, meas=None)
    found = [c for c in found if c.code not in ("most_rejected",)]
    return "".join(f"; {c.code}: {c.message}" for c in found)


def _model_track(sim_map):
    """(particles, arrival_s) of the simulated leading pulse at every bead, or None (``particle_offset`` check)."""
    try:
        tr = analysis.track_pulse(sim_map)
    except analysis.AnalysisError:
        return None
    return np.asarray(tr.particles), np.asarray(tr.mean_arrival_s(), dtype=float)


def _machine():
    return f"{platform.python_implementation()} {platform.python_version()} on {platform.system()} ({os.cpu_count()} CPUs)"
