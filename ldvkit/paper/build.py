"""``run_paper``: every computation, figure and claim of the reproduction, on one executor.

Stages (a progress bar counts them): the four numerical chains, the measured folders and the
first width tasks are queued on the executor; the mass-ratio scan (coarse grid, then refinement
rounds) and the striker scan run through the sweep engine (:func:`ldvkit.sweep.run`) on the same
executor; the widths at the located anti-resonances and their synthetic experiments follow; the
figures are rendered in the pool; ``claims.json``, ``data.h5``, ``figures/*.png`` and
``paper.html`` are written last, each atomically.

:func:`run_paper` is those stages in order: :func:`_prepare` (every refusal, before anything runs),
:func:`_submit_tasks`, :func:`_coarse_scan`, :func:`_gather_tasks`, :func:`_early_figures`,
:func:`_refine_scan`, :func:`_striker_scan`, :func:`_widths`, :func:`_late_figures`, :func:`_write`.
"""
from __future__ import annotations

import contextlib
import os
import platform
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

import sim

from .. import analysis  # noqa: F401  (imported before forking: scipy.signal & co. once, in the parent)
from .. import plot, sweep
from .._files import atomic_write, write_json
from .._pool import use_pool
from .._version import __version__
from ..defaults import DT_S, METHOD
from ..sweep import dask_executor
from ..sweep.metrics import scan_metric, striker_train_metric
from . import claims as _claims
from . import figures as F
from . import scan as S
from .aliasing import demonstration
from .cases import case_run, striker_map
from .config import AR_LITERATURE, AR_REFERENCE, CASES, R_LITERATURE, SCAN_DT_S, SCAN_METHOD, settings
from .datafile import write_data
from .measured import measured_run
from .page import render_page
from .widths import analytic_width, synth_width, width_run

__all__ = ["run_paper", "default_measured", "OUTPUTS"]

#: Files ``run_paper`` writes in OUT (besides ``figures/NAME.png``).
OUTPUTS = ("paper.html", "claims.json", "data.h5")

_MARKERS = ("claims.json", "paper.html")

#: The progress bar's stages, in order (``timings_s`` has one entry each).
STAGES = ("warm-up", "chains, measured data", "mass-ratio scan", "scan refinement", "striker scan", "widths",
          "figures", "writing")


def default_measured() -> Path | None:
    """The bundled ``sample_data`` folder (AR1, R1, AR2, R2 shot folders) of a source checkout, if present."""
    here = Path(__file__).resolve().parents[2] / "sample_data"
    return here if (here / "R1" / "experiment.toml").is_file() else None


def _check_out(out) -> Path:
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"-o {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not any((out / m).exists() for m in _MARKERS):
        raise ValueError(f"-o {out}: the folder is not empty and holds no earlier 'ldvkit paper' output "
                         f"({' or '.join(_MARKERS)}); refusing to write into it")
    return out


def _measured_folders(measured, cases):
    """``{case: folder or None}`` for the measured data; raises for a named folder without any case."""
    root = Path(measured) if measured is not None else default_measured()
    if root is None:
        return {c: None for c in cases}, None
    if not root.is_dir():
        raise OSError(f"--measured {root}: no such folder")
    found = {c: (root / c if (root / c / "experiment.toml").is_file() else None) for c in cases}
    if measured is not None and not any(found.values()):
        raise ValueError(f"--measured {root}: holds none of the shot folders {', '.join(cases)} "
                         "(each with an experiment.toml)")
    return found, root


@contextlib.contextmanager
def _executor(jobs, scheduler):
    """A process pool of ``jobs`` workers (fork: they inherit the warmed numba cache and matplotlib), or Dask."""
    if scheduler:
        with dask_executor(scheduler, n_workers=jobs) as ex:
            yield ex, f"dask {scheduler}"
        return
    with use_pool(jobs) as ex:
        yield ex, f"process pool, {jobs} workers"


def _warm():
    """Compile (or load from the numba cache) the two integrators the run uses, import the analysis and
    draw one small figure, in the parent: forked workers inherit all of it.  (``sim.warmup()`` would also
    compile the Verlet and damped kernels, which the reproduction never runs: ~5 s more on a cold cache.)"""
    ch = sim.paper_chain("R1", 4)
    for method in (METHOD, SCAN_METHOD):
        sim.simulate(ch, t_end=2e-6, dt=DT_S, method=method).total_energy()
    with plot.paper_style():
        fig = plot.new_figure(1, 1, dpi=20)
        fig.add_subplot().set_title(r"$\pi/2$")
        plot.figure_png(fig)


def _collect(futures, what, notes):
    """Results of the futures that succeeded; a failure (bad chain for the synthetic trigger, no frame to
    count...) becomes a note on the page and leaves that point out, never the whole run."""
    out = []
    for f in futures:
        try:
            out.append(f.result())
        except (ValueError, RuntimeError, OSError) as e:
            notes.append(f"{what} failed: {type(e).__name__}: {e}")
    return out


def _sweep(grid, ex, **kw):
    df = sweep.run(grid, executor=ex, progress=False, **kw)
    bad = df[df["status"] != "ok"]
    return df, [f"{r.error}" for r in bad.itertuples()]


class _Stages:
    """The progress bar over :data:`STAGES` and each stage's wall time (s)."""

    def __init__(self, progress):
        self.bar = tqdm(total=len(STAGES), desc="ldvkit paper", unit="stage", disable=not progress)
        self.timings = {}

    def start(self, name):
        self.bar.set_postfix_str(name)
        self.timings[name] = time.perf_counter()

    def done(self, name):
        self.timings[name] = round(time.perf_counter() - self.timings[name], 2)
        self.bar.update()

    @contextlib.contextmanager
    def stage(self, name):
        self.start(name)
        yield
        self.done(name)


def _prepare(out, quick, jobs, measured):
    """Every refusal before anything runs: ``(settings, out, {case: folder}, measured root, jobs)``."""
    s = settings(quick)
    out = _check_out(out)
    folders, measured_root = _measured_folders(measured, s.measured_cases)
    if measured_root is not None:
        o, r = out.resolve(), measured_root.resolve()
        if o == r or r in o.parents or o in r.parents:
            raise ValueError(f"-o {out}: inside (or containing) the measured data folder {measured_root}; "
                             "choose an output folder elsewhere (input folders are never written to)")
    if jobs is None:
        try:
            jobs = max(1, min(4, len(os.sched_getaffinity(0))))
        except AttributeError:
            jobs = max(1, min(4, os.cpu_count() or 1))
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs={jobs!r}; need an integer >= 1")
    return s, out, folders, measured_root, jobs


def _submit_tasks(ex, s, folders):
    """Queue the four chains, the measured folders, AR1's widths and the striker map: ``{name: future(s)}``."""
    return {"cases": {c: ex.submit(case_run, c, s) for c in CASES},
            "measured": {c: ex.submit(measured_run, str(folders[c]), c) for c in CASES if folders.get(c)},
            "width_ar1": ex.submit(width_run, 1.0, "AR1", s),
            "synth_ar1": ex.submit(synth_width, 1.0, "AR1", s, 1001),
            "striker_map": ex.submit(striker_map, min(s.striker_ratios), s)}


def _scan_options(s):
    """The sweep options of the mass-ratio scan (AR1's heavy beads, the kept fraction of :func:`scan_metric`)."""
    return dict(case="AR1", n_beads=s.scan_beads, energy_at=(s.scan_particles[0],), t_end=s.scan_t_end_s,
                metrics=[scan_metric], sample_rate=s.scan_sample_rate_hz, dt=SCAN_DT_S, method=SCAN_METHOD)


def _sorted_scan(df):
    xs = df["mass_ratio"].to_numpy(float)
    ys = df["lead_ratio"].to_numpy(float) if "lead_ratio" in df else np.full(len(df), np.nan)
    o = np.argsort(xs)
    return xs[o], ys[o]


def _coarse_scan(ex, s):
    """The coarse mass-ratio grid through the sweep engine: ``(mass ratios, kept fractions, errors)``, sorted."""
    df, errs = _sweep({"mass_ratio": S.coarse_points(s.scan_points, *s.scan_range)}, ex, **_scan_options(s))
    xs, ys = _sorted_scan(df)
    return xs, ys, list(errs)


def _gather_tasks(results, tasks, folders, measured, measured_root, notes):
    """The four chains' and the measured folders' results into ``results`` (a measured folder that fails is a note)."""
    results["cases"] = {c: f.result() for c, f in tasks["cases"].items()}
    results["measured"] = {}
    for c, f in tasks["measured"].items():
        try:
            results["measured"][c] = f.result()
        except (ValueError, OSError) as e:
            notes.append(f"measured {c} ({folders[c]}): not usable: {e}")
    results["measured_source"] = str(measured_root) if measured_root else None
    results["measured_bundled"] = measured is None and measured_root is not None
    if results["measured_bundled"]:
        notes.append("The 'measured' data are the bundled sample_data folders: synthetic experiments made by "
                     "ldvkit synth from this simulator (noise, decoder filter, ADC, jitter, v0 scatter). Their "
                     "agreement with the simulation checks the measurement pipeline, not the paper's experiment; "
                     "pass --measured DIR with laboratory data for that.")


def _early_figures(ex, results, s):
    """Submit the figures that need only the chains and the measured data (ahead of the later sweeps)."""
    cs = results["cases"]
    meas = results["measured"]
    args = {
        "fig2_surface": (F.fig2_surface, ({c: cs[c]["surface"] for c in ("AR2", "R1", "R2")},
                                          {c: cs[c]["inset"] for c in ("AR2", "R1", "R2")},
                                          {c: meas.get(c) for c in ("AR2", "R1", "R2")})),
        "fig3_spectra": (F.fig3_spectra, ({c: cs[c]["freq"] for c in ("AR2", "R1", "R2")},
                                          {c: cs[c]["wavenumber"] for c in ("AR2", "R1", "R2")})),
        "fig4_energy": (F.fig4_energy, ({c: {**cs[c]["energy"]} for c in CASES}, meas, s.n_beads)),
        "figS5_aliasing": (F.fig_aliasing, (results["aliasing"]["pi_half"], "π/2")),
        "figS6_aliasing": (F.fig_aliasing, (results["aliasing"]["048pi"], "0.48π")),
    }
    return {name: ex.submit(fn, *a) for name, (fn, a) in args.items()}


def _refine_scan(ex, s, xs, ys, failed, engine, notes):
    """Refinement rounds around the extrema, then the located extrema: ``results["scan"]``."""
    for r, n_new in enumerate(s.scan_refine):
        new = S.refine_points(xs, ys, n_new, round_index=r, min_x=s.scan_min_refined)
        if new.size == 0:
            break
        dfn, errs = _sweep({"mass_ratio": new}, ex, **_scan_options(s))
        failed += errs
        xs = np.concatenate([xs, dfn["mass_ratio"].to_numpy(float)])
        ys = np.concatenate([ys, dfn["lead_ratio"].to_numpy(float)])
        o = np.argsort(xs)
        xs, ys = xs[o], ys[o]
    if failed:
        notes.append(f"mass-ratio scan: {len(failed)} point(s) failed, e.g. {failed[0]}")
    return {"mass_ratio": xs, "kept_fraction": ys, "located": S.locate_extrema(xs, ys), "failed": failed,
            "particles": list(s.scan_particles), "window": s.scan_window, "n_beads": s.scan_beads,
            "engine": f"ldvkit.sweep.run on a {engine}"}


def _striker_scan(ex, s, engine, notes):
    """AR2 struck by strikers of every mass ratio of Fig. S7 (the sweep engine): ``results["striker"]``."""
    dfs, errs = _sweep({"striker_mass_ratio": list(s.striker_ratios)}, ex, case="AR2", n_beads=s.striker_beads,
                       energy_at=(40,), t_end=s.striker_t_end_s, metrics=[striker_train_metric],
                       sample_rate=s.striker_sample_rate_hz, dt=s.dt_s, method=s.method)
    arrays = dfs.attrs.get("arrays", {})
    points = []
    for i, row in enumerate(dfs.itertuples()):
        pk = arrays.get(i, {}).get("peak_forces_N") if isinstance(arrays, dict) else None
        if pk is None and isinstance(arrays, (list, tuple)) and i < len(arrays):
            pk = arrays[i].get("peak_forces_N")
        if getattr(row, "status", "ok") != "ok":
            continue                          # failed points are listed in the notes below
        points.append({"striker_mass_ratio": float(row.striker_mass_ratio),
                       "n_pulses": int(getattr(row, "n_pulses", 0)),
                       "lead_force_N": float(getattr(row, "lead_force_N", np.nan)),
                       "lead_speed_m_s": float(getattr(row, "lead_speed_m_s", np.nan)),
                       "t_cut_s": float(getattr(row, "t_cut_s", np.nan)),
                       "peak_forces_N": np.asarray(pk if pk is not None else [], dtype=float)})
    if errs:
        notes.append(f"striker scan: {len(errs)} point(s) failed, e.g. {errs[0]}")
    return {"points": points, "contact": s.striker_beads // 3, "n_beads": s.striker_beads,
            "engine": f"ldvkit.sweep.run on a {engine}"}


def _widths(ex, s, results, tasks, notes):
    """Widths at the located anti-resonances (simulated and synthetic experiments): ``results["width"]``."""
    ars = [d["mass_ratio"] for d in results["scan"]["located"]["anti_resonances"]]
    f_w = [ex.submit(width_run, e, f"AR{i + 1}", s) for i, e in enumerate(ars[1:s.width_n_ar], start=1)]
    f_y = [ex.submit(synth_width, e, f"AR{i + 1}", s, 1001 + i) for i, e in enumerate(ars[1:s.synth_n_ar], start=1)]
    results["striker"]["surface"] = tasks["striker_map"].result()
    e_an = np.geomspace(0.01, 1.0, 200)
    return {"analytic": {"mass_ratio": e_an, "width": analytic_width(e_an),
                         "formula": "long-wavelength: 4.97 sqrt(D), D = 4(1-e+e²)/(1+e)²"},
            "simulated": _collect([tasks["width_ar1"]] + f_w, "width simulation", notes),
            "synthetic": _collect([tasks["synth_ar1"]] + f_y, "synthetic width experiment", notes)}


def _late_figures(ex, results, s, futs):
    """Submit the striker, width and scan figures; wait for every figure: ``{name: PNG bytes}``."""
    st, w, sc = results["striker"], results["width"], results["scan"]
    args = {
        "figS7_striker": (F.figS7_striker, ([p["striker_mass_ratio"] for p in st["points"]],
                                            [p["peak_forces_N"] for p in st["points"]], st["surface"], st["contact"])),
        "figS8_width": (F.figS8_width, (w["analytic"], w["simulated"], w["synthetic"])),
        "fig_massratio_scan": (F.fig_massratio_scan, (sc["mass_ratio"], sc["kept_fraction"], sc["located"],
                                                      AR_LITERATURE, R_LITERATURE, AR_REFERENCE, s.scan_particles)),
    }
    futs = dict(futs, **{name: ex.submit(fn, *a) for name, (fn, a) in args.items()})
    return {name: futs[name].result() for name in F.FIGURES}


def _write(out, results, pngs, meta, stages, t_start):
    """claims.json, data.h5, the figures and paper.html, each atomically; returns the claims."""
    claim_list = _claims.evaluate(results)
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    for name, png in pngs.items():
        atomic_write(out / "figures" / f"{name}.png", png)
    write_data(out / "data.h5", results, meta)
    write_json(claim_list, out / "claims.json")      # strict JSON, as summary.json and fit.json
    stages.timings["writing"] = round(time.perf_counter() - stages.timings["writing"], 2)   # all but the page
    stages.timings["total_s"] = round(time.perf_counter() - t_start, 2)
    meta["timings_s"] = dict(stages.timings)
    atomic_write(out / "paper.html", render_page(results, claim_list, pngs, meta))
    stages.bar.update()
    stages.bar.close()
    return claim_list


def run_paper(out, *, quick=False, jobs=None, scheduler=None, measured=None, progress=True) -> dict:
    """Reproduce the paper's figures and claims into ``out``.

    Parameters
    ----------
    out : path
        Output folder: ``paper.html``, ``claims.json``, ``data.h5``, ``figures/*.png``.  Created if
        missing; an earlier output there is replaced file by file; a non-empty folder without
        one is refused.
    quick : bool
        The small run of :func:`ldvkit.paper.config.settings` (tests, a first look).
    jobs : int, optional
        Workers (default: the CPUs, at most 4).
    scheduler : str, optional
        ``"local"`` (a Dask LocalCluster of ``jobs`` workers) or a Dask scheduler address; default a
        local process pool.
    measured : path, optional
        Folder holding the measured shot folders ``AR1``, ``R1``, ``AR2``, ``R2`` (any subset);
        default the bundled ``sample_data``.
    progress : bool
        A progress bar over the stages.

    Returns
    -------
    dict
        ``{"claims": [...], "outputs": {...}, "timings_s": {...}, "settings": {...}}``.

    Raises
    ------
    ValueError, OSError
        A bad OUT or --measured folder (before anything runs).
    """
    t_start = time.perf_counter()
    s, out, folders, measured_root, jobs = _prepare(out, quick, jobs, measured)
    stages = _Stages(progress)
    notes = []
    with stages.stage("warm-up"):
        _warm()
    results = {"settings": s.as_dict()}
    with _executor(jobs, scheduler) as (ex, engine):
        with stages.stage("chains, measured data"):
            tasks = _submit_tasks(ex, s, folders)
            results["aliasing"] = {"pi_half": demonstration(0.5), "048pi": demonstration(0.48)}
        with stages.stage("mass-ratio scan"):
            xs, ys, failed = _coarse_scan(ex, s)
        _gather_tasks(results, tasks, folders, measured, measured_root, notes)
        futs = _early_figures(ex, results, s)        # to the pool now, ahead of the refinement and striker sweeps
        with stages.stage("scan refinement"):
            results["scan"] = _refine_scan(ex, s, xs, ys, failed, engine, notes)
        with stages.stage("striker scan"):
            results["striker"] = _striker_scan(ex, s, engine, notes)
        with stages.stage("widths"):
            results["width"] = _widths(ex, s, results, tasks, notes)
        with stages.stage("figures"):
            pngs = _late_figures(ex, results, s, futs)
    stages.start("writing")
    meta = {"ldvkit_version": __version__, "quick": bool(quick), "jobs": int(jobs), "engine": engine,
            "scheduler": scheduler, "measured_source": results["measured_source"], "notes": notes,
            "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}",
            "settings": s.as_dict()}
    claim_list = _write(out, results, pngs, meta, stages, t_start)
    return {"claims": claim_list, "outputs": {"paper.html": str(out / "paper.html"),
                                              "claims.json": str(out / "claims.json"),
                                              "data.h5": str(out / "data.h5"),
                                              "figures": [str(out / "figures" / f"{n}.png") for n in F.FIGURES]},
            "timings_s": meta["timings_s"], "settings": s.as_dict(), "notes": notes}
