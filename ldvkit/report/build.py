"""Build the report of a shot folder: HTML page, summary.json, stitched.h5 and figures.

``build_report(folder, out)`` reads every shot (:func:`ldvkit.io.read_folder`), finds impacts
and aligns (:func:`ldvkit.align.process`), stitches a surface map (:func:`ldvkit.stitch.stitch`),
computes spectra, leading-pulse energy, pulse speed and width (:mod:`ldvkit.analysis`), and
— with ``compare_sim`` — the same quantities for the described chain from :mod:`sim`.  Output
goes to a temporary sibling of OUT and is swapped in at the end (:mod:`ldvkit.report.outdir`);
FOLDER is only read.
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import figures as _figs
from .._files import default_permissions
from .outdir import check_out, staging_dir, swap_in
from .summary import json_safe, shot_entries, write_json

__all__ = ["build_report", "default_jobs", "Quantities", "compute_quantities", "choose_runs", "simulate_chain", "pick_triplet",
           "pick_overlay_particles"]


# ---------------------------------------------------------------------------------------------
# analysis of one map (measured or simulated)
# ---------------------------------------------------------------------------------------------
@dataclass
class Quantities:
    """The physics the report shows for one surface map (all SI; NaN where undefined).

    Attributes
    ----------
    energy : dict
        ``{t_s, mean, std, n}``: leading-pulse energy / nominal E0 over repetitions (ddof=1).
    frequency : dict or None
        ``{f_hz, particles, amplitude (n_f, n_p)}``.
    wavenumber : dict
        mode (``"mixed"``, ``"heavy"``, ``"light"``) -> ``{t_s, k, amplitude (n_k, n_t)}``.
    pulse_speed_m_s : float, m/s
    pulse_speed_profile : dict
        ``{particle, speed_m_s}``.
    wavelength_particles : float
        Solitary-wave width (n + 1 rule), particles.
    notes : list of str
        What could not be computed, and why.
    runs : dict
        Particle range (first, last) each analysis used (:func:`choose_runs`).
    """

    energy: dict
    frequency: dict | None = None
    wavenumber: dict = field(default_factory=dict)
    pulse_speed_m_s: float = float("nan")
    pulse_speed_profile: dict = field(default_factory=lambda: {"particle": [], "speed_m_s": []})
    wavelength_particles: float = float("nan")
    notes: list = field(default_factory=list)
    runs: dict = field(default_factory=dict)


def _nan_energy(smap):
    n = smap.t.size
    return {"t_s": smap.t.copy(), "mean": np.full(n, np.nan), "std": np.full(n, np.nan), "n": np.zeros(n, int)}


def choose_runs(smap) -> dict:
    """Particle ranges (first, last) each analysis uses: the longest run of consecutive particles with
    data long enough for it (None where there is none).  Keys ``energy``, ``spectra``, ``waves``."""
    window = energy_window(smap)
    measured = [int(p) for p, n in zip(smap.particles, smap.count()) if n > 0]
    span = (measured[0], measured[-1]) if len(measured) >= 3 else None
    return {"energy": longest_run(smap, min_len=window + 2), "spectra": longest_run(smap, min_len=4),
            "waves": longest_run(smap, min_len=3),
            # the pulse speed is a fit of arrival time against position over every measured particle:
            # a missing particle (a NaN row of the map) leaves a gap in the fit, not a shorter range
            "speed": span}


def compute_quantities(smap, *, what: str = "measured", runs: dict | None = None) -> Quantities:
    """Run the analysis the report shows on ``smap``.

    Parameters
    ----------
    smap : SurfaceMap
    what : str
        Label used in the notes (``"measured"``, ``"simulation"``).
    runs : dict, optional
        Particle ranges to use (:func:`choose_runs`; default: chosen on ``smap``).  The simulation is
        analysed on the measured map's ranges, so both sides of every comparison cover the same particles.

    Notes
    -----
    A quantity that cannot be computed on this map (too few particles, no light particles for
    the heavy/light separation, ...) is left NaN/None and explained in ``notes``: the
    report still gets written and says so.
    """
    from .. import analysis
    notes = []
    own = runs is None
    runs = choose_runs(smap) if own else runs
    full = (int(smap.particles[0]), int(smap.particles[-1]))

    def attempt(label, fn):
        try:
            return fn()
        except (ValueError, np.linalg.LinAlgError) as e:
            notes.append(f"{what} {label}: not computed ({e})")
            return None

    def view(key, label, need):
        run = runs.get(key)
        if run is None:
            notes.append(f"{what} {label}: not computed (needs {need} consecutive particles with data)")
            return None, None
        if run != full and own:
            notes.append(f"{what} {label}: computed on particles {run[0]}-{run[1]}, the longest run of "
                         f"consecutive particles with data")
        return run, (smap if run == full else smap.select(particles=run))

    window = energy_window(smap)
    run, sel = view("energy", "leading-pulse energy", window + 2)
    en = None if sel is None else attempt("leading-pulse energy",
                                          lambda: analysis.leading_pulse_energy(sel, window=window))
    energy = _nan_energy(smap) if en is None else {"t_s": en.t_s, "mean": en.mean, "std": en.std, "n": en.n,
                                                   "window": en.window}
    q = Quantities(energy=energy, notes=notes)
    fr = attempt("frequency map", lambda: analysis.frequency_map(smap))
    if fr is not None:
        q.frequency = _frequency_dict(fr, smap)
    homogeneous = bool(np.all(smap.heavy) or not np.any(smap.heavy))
    modes = ("mixed",) if homogeneous else ("mixed", "heavy", "light")
    if homogeneous and own:
        notes.append("homogeneous chain (all particles alike): wavenumber maps of all particles only, no "
                     "heavy/light separation")
    run, sel = view("spectra", "wavenumber maps", 4)
    if sel is not None:
        for mode in modes:
            wk = attempt(f"wavenumber map ({mode})",
                         lambda: analysis.wavenumber_map(sel, mode=mode, nfft=_wavenumber_nfft(run, mode)))
            if wk is not None:
                q.wavenumber[mode] = _wavenumber_dict(wk)
    speed_parts = runs.get("speed")
    if speed_parts is None:
        notes.append(f"{what} pulse speed: not computed (needs 3 particles with data)")
    else:
        sel = smap if speed_parts == full else smap.select(particles=speed_parts)
        sp = attempt("pulse speed", lambda: analysis.pulse_speed(sel))
        if sp is not None:
            q.pulse_speed_m_s = float(sp["pulse_speed_m_s"])
            prof = sp["pulse_speed_profile"]
            q.pulse_speed_profile = {"particle": np.asarray(prof["particle"]),
                                     "speed_m_s": np.asarray(prof["speed_m_s"])}
    run, sel = view("waves", "solitary-wave width", 3)
    if sel is not None:
        w = attempt("solitary-wave width", lambda: analysis.solitary_wave_width(sel))
        if w is not None:
            q.wavelength_particles = float(w["wavelength_particles"])
    q.runs = runs
    return q


def energy_window(smap) -> int:
    """Particles summed for the leading-pulse energy: 9 for a first-resonance chain (mass ratio
    0.59, R1: the beating packet is wider), else 7 (paper supplement)."""
    m = np.asarray(smap.masses_kg, dtype=float)
    h = np.asarray(smap.heavy, dtype=bool)
    if h.any() and (~h).any():
        ratio = float(np.median(m[~h]) / np.median(m[h]))     # median: a sensor bead's mass does not count
        if 0.5 <= ratio <= 0.7:
            return 9
    return 7


def longest_run(smap, min_len: int = 4):
    """(first, last) particle numbers of the longest run of consecutive particles that all have
    data in some repetition, or None when shorter than ``min_len``."""
    have = smap.count() > 0
    parts = [int(p) for p in smap.particles]
    best, i, n = None, 0, len(parts)
    while i < n:
        if not have[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and have[j + 1] and parts[j + 1] == parts[j] + 1:
            j += 1
        if best is None or j - i > best[1] - best[0]:
            best = (i, j)
        i = j + 1
    if best is None or best[1] - best[0] + 1 < min_len:
        return None
    return parts[best[0]], parts[best[1]]


def _wavenumber_nfft(run, mode) -> int:
    """FFT length along the chain: the profile zero-padded 4x (a power of two, >= 64), so the few tens of
    particles measured give a smooth spectrum (the resolution stays 2 pi / n_particles)."""
    n = run[1] - run[0] + 1
    if mode != "mixed":
        n = (n + 1) // 2
    return max(64, 1 << int(np.ceil(np.log2(4 * n))))


def _frequency_dict(fr, smap):
    f, P = np.asarray(fr[0]), np.asarray(fr[1])         # P: (n_p, n_f)
    return {"f_hz": f, "particles": np.asarray(smap.particles), "amplitude": P.T}


def _wavenumber_dict(wk):
    t, k, P = wk[0], wk[1], wk[2]                        # P: (n_k, n_t)
    return {"t_s": np.asarray(t), "k": np.asarray(k), "amplitude": np.asarray(P)}


# ---------------------------------------------------------------------------------------------
# the simulation of the described chain
# ---------------------------------------------------------------------------------------------
def simulate_chain(chain, striker_radius_m, v0, t_end, sample_rate):
    """Simulate ``chain`` (a :class:`sim.Chain`) struck at ``v0`` and return a one-repetition map.

    Parameters
    ----------
    chain : sim.Chain
    striker_radius_m : float, m
    v0 : float, m/s
        Nominal impact velocity (the measured map is rescaled to it).
    t_end : float, s
    sample_rate : float, Hz

    Returns
    -------
    SurfaceMap
        Every bead, ``stitching == "simulation"``.
    """
    import sim
    from ..surface import SurfaceMap
    res = sim.simulate(chain, t_end=float(t_end), striker=sim.Striker(velocity=float(v0), radius=float(striker_radius_m)),
                       sample_rate=float(sample_rate))
    return SurfaceMap.from_result(res)


def _sim_on_grid(sim_map, t):
    """``sim_map`` with its velocities linearly interpolated onto the time grid ``t`` (s)."""
    from ..surface import SurfaceMap
    if sim_map.t.size == t.size and np.allclose(sim_map.t, t, rtol=0, atol=1e-12):
        return sim_map
    v = np.empty((1, sim_map.n_p, t.size))
    for i in range(sim_map.n_p):
        # at rest before the impact; NaN past the end of the simulation
        v[0, i] = np.interp(t, sim_map.t, sim_map.v[0, i], left=0.0, right=np.nan)
    return SurfaceMap(t, sim_map.particles, v, sim_map.positions_m, sim_map.masses_kg, sim_map.heavy,
                      sim_map.striker_velocity_m_s, sim_map.v0_nominal, sim_map.striker_mass_kg, sim_map.bead_beta,
                      sim_map.stitching, sim_map.repetitions, sim_map.chain, dict(sim_map.provenance))


# ---------------------------------------------------------------------------------------------
# choices of what to show
# ---------------------------------------------------------------------------------------------
def pick_overlay_particles(smap, n: int = 3) -> list[int]:
    """Up to ``n`` particles spread over the measured range, preferring those with most repetitions."""
    counts = smap.count()
    have = smap.particles[counts > 0]
    if have.size <= n:
        return [int(p) for p in have]
    idx = np.unique(np.linspace(0, have.size - 1, n).round().astype(int))
    return [int(have[i]) for i in idx]


def pick_triplet(smap) -> int | None:
    """First particle of three successive measured particles, heavy-light-heavy where the chain
    has light particles, nearest the middle of the measured range; None if there is none."""
    have = set(int(p) for p, c in zip(smap.particles, smap.count()) if c > 0)
    heavy = {int(p): bool(h) for p, h in zip(smap.particles, smap.heavy)}
    any_light = not all(heavy.values())
    cands = []
    for p in sorted(have):
        if p + 1 in have and p + 2 in have:
            if not any_light or (heavy[p] and not heavy[p + 1] and heavy[p + 2]):
                cands.append(p)
    if not cands:
        return None
    mid = 0.5 * (min(have) + max(have))
    return min(cands, key=lambda p: (abs(p + 1 - mid), p))


def _peak_time(t, v):
    if not np.any(np.isfinite(v)):
        return np.nan
    return float(t[int(np.nanargmax(v))])


# ---------------------------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------------------------
def default_jobs() -> int:
    """Worker processes used when ``jobs`` is None: the CPUs available to this process, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                 # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def build_report(folder, out, *, compare_sim: bool | None = None, rescale: bool = True, method: str = "hertz",
                 jobs: int | None = None, progress: bool = True, dpi: float = _figs.DPI) -> dict:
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
    jobs : int, optional
        Worker processes for alignment, the simulation and figures (1: all in this process; default
        :func:`default_jobs`, the available CPUs up to 4).
    progress : bool
        Progress bars (tqdm) while shots are read and processed.
    dpi : float
        PNG resolution.

    Returns
    -------
    dict
        The summary, as written to ``OUT/summary.json``.

    Raises
    ------
    ValueError
        Unsafe OUT; no shot could be read; every shot rejected (the message says why).
    OSError
        FOLDER missing or unreadable.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = _build(folder, out, compare_sim=compare_sim, rescale=rescale, method=method, jobs=jobs,
                         progress=progress, dpi=dpi, caught=caught)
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


def _build(folder, out, *, compare_sim, rescale, method, jobs, progress, dpi, caught):
    from .._version import __version__
    from .. import align, io, stitch as _stitch
    from ..io import hdf5
    t_start = time.perf_counter()
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"shot folder {folder} does not exist or is not a directory")
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    out_r = check_out(folder, out)
    timings = {}

    t0 = time.perf_counter()
    shotset = io.read_folder(folder, progress=progress)
    timings["read_s"] = time.perf_counter() - t0
    experiment = shotset.experiment
    if len(shotset.shots) == 0:
        why = "; ".join(f"{f}: {r}" for f, r in list(shotset.errors)[:3])
        raise ValueError(f"{folder}: no shot could be read ({len(shotset.errors)} unreadable"
                         f"{', e.g. ' + why if why else ''}; {len(shotset.ignored_files)} files ignored)")

    notes = []
    sim_args = None
    if compare_sim is None or compare_sim:
        try:
            sim_chain = experiment.chain.to_sim()
        except (ValueError, ImportError) as e:
            if compare_sim:
                raise ValueError(f"--compare-sim: the chain in {folder}/experiment.toml cannot be simulated: {e}") from e
            notes.append(f"simulation comparison skipped: the chain cannot be simulated ({e})")
        else:
            # long enough for every record after its impact, at the shots' sample rate
            fs = float(np.median([s.sample_rate for s in shotset.shots]))
            t_end = max(float(s.time[-1] - s.time[0]) for s in shotset.shots)
            sim_args = (sim_chain, experiment.striker.radius_m, experiment.striker.velocity_m_s, t_end, fs)
    executor = None
    sim_future = None
    figure_futures = {}
    pngs = {}
    if jobs > 1:
        # one pool for the simulation (its first run compiles the kernel: start it now) and the figures
        from concurrent.futures import ProcessPoolExecutor
        _figs.warm_up()
        executor = ProcessPoolExecutor(max_workers=jobs, mp_context=_figs._pool_context())
        if sim_args is not None:
            sim_future = executor.submit(simulate_chain, *sim_args)

    def submit(tasks):
        for task in tasks:
            if executor is None:
                pngs[task.name] = _figs.render_one(task, dpi)
            else:
                figure_futures[task.name] = executor.submit(_figs.render_one, task, dpi)

    staged = None
    try:
        t0 = time.perf_counter()
        processed = align.process(shotset, method=method, progress=progress, jobs=jobs)
        entries = shot_entries(processed.records, shotset.errors)
        if processed.options.get("window_fallback"):
            tw = processed.t
            notes.append(f"no shot's record covers the default window -0.1..1.5 ms from the "
                         f"impact: aligned on the largest window every ok shot covers, "
                         f"{tw[0] * 1e3:.4g}..{tw[-1] * 1e3:.4g} ms")
        timings["align_s"] = time.perf_counter() - t0
        if not any(e["status"] == "ok" for e in entries):
            reasons = sorted({e["reason"] for e in entries})
            raise ValueError(f"{folder}: no usable shot: all {len(entries)} rejected ({'; '.join(reasons[:3])})")

        t0 = time.perf_counter()
        smap = _stitch.stitch(processed, experiment, rescale=rescale)
        timings["stitch_s"] = time.perf_counter() - t0
        t_fig = time.perf_counter()
        early = _early_tasks(entries, smap)
        submit(early)
        t0 = time.perf_counter()
        meas = compute_quantities(smap, what="measured")
        timings["analysis_s"] = time.perf_counter() - t0
        notes += meas.notes

        sim_map = sim_q = None
        if sim_args is not None:
            t0 = time.perf_counter()
            sim_full = sim_future.result() if sim_future is not None else simulate_chain(*sim_args)
            # the same particles as measured (the chain may be longer than the measured stretch)
            sim_map = _sim_on_grid(sim_full, smap.t).select(particles=(int(smap.particles[0]),
                                                                       int(smap.particles[-1])))
            timings["simulate_wait_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            sim_q = compute_quantities(sim_map, what="simulation", runs=meas.runs)
            timings["sim_analysis_s"] = time.perf_counter() - t0
            notes += sim_q.notes
        late = _late_tasks(smap, meas, sim_map, sim_q)
        submit(late)
        tasks = early + late
        from tqdm.auto import tqdm
        with tqdm(total=len(tasks), initial=len(pngs), desc="figures", unit="fig", disable=not progress,
                  leave=False) as bar:
            for name, fut in figure_futures.items():
                pngs[name] = fut.result()
                bar.update()
        timings["figures_s"] = time.perf_counter() - t_fig

        staged = staging_dir(out_r)
        (staged / "figures").mkdir()
        for task in tasks:
            (staged / "figures" / f"{task.name}.png").write_bytes(pngs[task.name])
        options = {"compare_sim": sim_map is not None, "rescale": bool(rescale), "method": method, "jobs": jobs,
                   "dpi": dpi}
        command = " ".join(["ldvkit report", shlex.quote(str(folder)), "-o", shlex.quote(str(out))]
                           + ([] if sim_map is not None else ["--no-compare-sim"]) + ([] if rescale else ["--raw"])
                           + ([] if method == "hertz" else ["--method", shlex.quote(method)]))
        provenance = {"source_folder": str(folder.resolve()), "command": command, "ldvkit_version": __version__,
                      "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                      "python": _machine(), "options": options}
        hdf5.save_map(smap, staged / "stitched.h5", provenance=provenance)
        summary = _summary(__version__, shotset, processed, entries, smap, meas, sim_map, sim_q, options,
                           notes, provenance)
        summary["warnings"] = _warning_lines(caught)
        timings["total_s"] = time.perf_counter() - t_start
        summary["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
        write_json(summary, staged / "summary.json")
        from .page import render_page
        page = render_page(summary, tasks, pngs, experiment, shotset, smap, meas, sim_q, processed)
        (staged / "report.html").write_text(page, encoding="utf-8")
        default_permissions(staged)
        swap_in(staged, out_r)
        staged = None
    finally:
        if staged is not None:
            import shutil
            shutil.rmtree(staged, ignore_errors=True)
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    return json_safe(summary)


def _summary(version, shotset, processed, entries, smap, meas, sim_map, sim_q, options, notes, provenance):
    ok_particles = sorted({e["particle"] for e in entries if e["status"] == "ok" and e["particle"] is not None})
    reps = sorted({e["repetition"] for e in entries if e["repetition"] is not None})
    s = {
        "ldvkit_version": version,
        "n_shots": len(entries),
        "shots": entries,
        "bad_shots": [{"file": e["file"], "reason": e["reason"]} for e in entries if e["status"] == "rejected"],
        "ignored_files": [str(f) for f in shotset.ignored_files],
        "particles": ok_particles,
        "repetitions": reps,
        "stitching": smap.stitching,
        "energy": {"t_s": smap.t, "mean": meas.energy["mean"], "std": meas.energy["std"],
                   "n": meas.energy["n"], "window_particles": meas.energy.get("window"),
                   "particles": meas.runs.get("energy")},
        "pulse_speed_m_s": meas.pulse_speed_m_s,
        "pulse_speed_profile": meas.pulse_speed_profile,
        "wavelength_particles": meas.wavelength_particles,
        "n_ok": sum(e["status"] == "ok" for e in entries),
        "n_rejected": sum(e["status"] == "rejected" for e in entries),
        "missing": [{"particle": int(p), "repetitions": [int(r) for r in rs]}
                    for p, rs in sorted(dict(getattr(processed, "missing", {}) or {}).items())],
        "v0_nominal_m_s": smap.v0_nominal,
        "E0_J": smap.E0_J,
        "options": options,
        "provenance": provenance,
        "notes": list(notes),
    }
    if sim_q is not None:
        s["simulation"] = {
            "energy": {"t_s": sim_map.t, "value": sim_q.energy["mean"]},
            "pulse_speed_m_s": sim_q.pulse_speed_m_s,
            "pulse_speed_profile": sim_q.pulse_speed_profile,
            "wavelength_particles": sim_q.wavelength_particles,
            "n_beads": int(sim_map.chain.n_beads) if sim_map.chain is not None else int(sim_map.n_p),
        }
    return s


def _early_tasks(entries, smap):
    """The figures that need only the shots and the map (inventory, alignment), in page order."""
    from ..plot import STATUS_CODES
    F = _figs.FigureTask
    tasks = []
    # inventory grid
    parts = sorted({e["particle"] for e in entries if e["particle"] is not None})
    reps = sorted({e["repetition"] for e in entries if e["repetition"] is not None})
    if parts and reps:
        grid = np.zeros((len(reps), len(parts)), dtype=int)
        for e in entries:
            if e["particle"] is None or e["repetition"] is None:
                continue
            i, j = reps.index(e["repetition"]), parts.index(e["particle"])
            code = STATUS_CODES[e["status"]]
            grid[i, j] = max(grid[i, j], code) if grid[i, j] != STATUS_CODES["ok"] else grid[i, j]
        tasks.append(F("inventory", "inventory", {"particles": parts, "repetitions": reps, "status": grid},
                       "Shots read, by particle and repetition: ok (green), rejected (red, reasons in the table "
                       "below), missing (grey).", "inventory"))
    # alignment
    rows = [e for e in entries if e["particle"] is not None]
    nan = float("nan")
    tasks.append(F("alignment", "alignment", {
        "particle": np.array([e["particle"] for e in rows], float),
        "repetition": np.array([e["repetition"] or 0 for e in rows], float),
        "impact_time_s": np.array([nan if e["impact_time_s"] is None else e["impact_time_s"] for e in rows]),
        "striker_velocity_m_s": np.array([nan if e["striker_velocity_m_s"] is None else e["striker_velocity_m_s"]
                                          for e in rows]),
        "ok": np.array([e["status"] == "ok" for e in rows], bool),
        "nominal": smap.v0_nominal},
        "Left: impact moment found on each shot's own time axis (the offset removed in alignment; the "
        "trigger instant is t = 0). Right: striker velocity of each shot; the dotted line is the nominal "
        "velocity the map is rescaled to.", "alignment"))
    ov = pick_overlay_particles(smap)
    if ov:
        tws = [_pulse_window(smap, [p], before=0.1e-3, after=0.25e-3) for p in ov]
        tasks.append(F("overlay", "overlay", {"smap": smap.select(particles=ov), "particles": ov, "t_windows": tws},
                       "Aligned velocity traces of every repetition (t = 0 at impact) for particles "
                       f"{', '.join(map(str, ov))} (top; dashed: their mean), and each repetition minus the mean "
                       "(bottom). Good alignment puts the repetitions on top of each other at the leading pulse; "
                       "a timing error leaves a residual shaped like the pulse's derivative.", "alignment"))
    return tasks


def _late_tasks(smap, meas, sim_map, sim_q):
    """The figures of the analysis and the simulation, in page order."""
    F = _figs.FigureTask
    tasks = []
    tasks.append(F("surface_map", "surface", {"smap": smap, "sim_map": sim_map},
                   "Surface map: particle velocity (colour) versus particle number and time after impact"
                   + ("; measured (left) and simulated for the described chain (right), same colour scale."
                      if sim_map is not None else ".") + " Grey: no data.", "surface"))
    # frequency maps
    panels = []
    for label, q in (("measured", meas), ("simulation", sim_q)):
        if q is not None and q.frequency is not None:
            fr = q.frequency
            panels.append({"x": fr["particles"], "y": fr["f_hz"] / 1e3, "z": fr["amplitude"],
                           "xlabel": "particle number", "ylabel": "frequency (kHz)", "title": label,
                           "ylim": (0.0, _f_top(meas.frequency if meas.frequency is not None else fr) / 1e3)})
    if panels:
        tasks.append(F("frequency_map", "spectra", {"panels": panels, "ncols": len(panels)},
                       "Frequency spectrum of each particle's velocity (amplitude in dB relative to the maximum)"
                       + (": measured (left), simulation (right)." if len(panels) > 1 else "."), "frequency"))
    # wavenumber maps
    panels = []
    for label, q in (("measured", meas), ("simulation", sim_q)):
        if q is None:
            continue
        for mode in ("mixed", "heavy", "light"):
            wk = q.wavenumber.get(mode)
            if wk is None:
                continue
            panels.append({"x": wk["t_s"] * 1e3, "y": wk["k"], "z": wk["amplitude"], "xlabel": "time (ms)",
                           "ylabel": "wavenumber (rad/particle)", "title": f"{label}: {mode}", "yticks_pi": True,
                           "dynamic_range_db": 40.0,
                           "ylim": (0.0, np.pi)})
    if panels:
        per_row = len(meas.wavenumber) or 1
        sep = per_row > 1
        order = ((" Top: measured; bottom: simulation." if sep else " Left: measured; right: simulation.")
                 if sim_q is not None and sim_q.wavenumber else "")
        tasks.append(F("wavenumber_map", "spectra", {"panels": panels, "ncols": per_row if sep else len(panels)},
                       "Spatial wavenumber spectrum of the particles' velocities at each time (dB relative to the "
                       "maximum; wavenumber in rad per particle, 0 to pi; Hann window along the chain, zero-padded 4x): "
                       + ("all particles mixed, then heavy and light particles separated (each sub-lattice has "
                          "twice the spacing, so its spectrum is symmetric about pi/2)." if sep else
                          "all particles.") + order, "wavenumber"))
    # energy
    e = meas.energy
    kw = {"t": e["t_s"], "mean": e["mean"], "std": e["std"], "n": e["n"]}
    if sim_q is not None:
        kw.update(sim_t=sim_q.energy["t_s"], sim_energy=sim_q.energy["mean"])
    tasks.append(F("energy", "energy", kw,
                   "Energy carried by the leading pulse (sum over the "
                   + (f"{e['window']} " if e.get("window") else "") +
                   "particles centred on the front-most velocity peak; it stops when the window reaches the last "
                   "particle) normalized by the nominal impact energy E0 = M0 v0^2 / 2; error bars: one standard "
                   "deviation over repetitions" + ("; solid line: simulation." if sim_q is not None else "."),
                   "energy"))
    prof = meas.pulse_speed_profile
    if len(prof["particle"]):
        kw = {"particle": prof["particle"], "speed_m_s": prof["speed_m_s"], "fitted": meas.pulse_speed_m_s}
        if sim_q is not None:
            kw.update(sim_particle=sim_q.pulse_speed_profile["particle"],
                      sim_speed_m_s=sim_q.pulse_speed_profile["speed_m_s"], sim_fitted=sim_q.pulse_speed_m_s)
        tasks.append(F("pulse_speed", "speed", kw,
                       "Leading-pulse speed between neighbouring measured particles, and the speed fitted over all "
                       "of them.", "speed"))
    first = pick_triplet(smap)
    if first is not None:
        trip = [first, first + 1, first + 2]
        tw = _pulse_window(smap, trip)
        kw = {"smap": smap.select(particles=trip), "first": first, "t_window": tw,
              "sim_map": None if sim_map is None else sim_map.select(particles=trip)}
        tasks.append(F("traces_hlh", "triplet", kw,
                       f"Velocity of three successive particles {first}, {first + 1}, {first + 2}: measured (mean over "
                       "repetitions, dashed red, band one standard deviation)"
                       + (" and numerical (solid; blue heavy, green light)." if sim_map is not None else "."),
                       "traces"))
    return tasks


def _f_top(fr, fraction=0.999, floor_hz=20e3):
    """Frequency below which ``fraction`` of the power lies (at least ``floor_hz``), Hz."""
    P = np.nansum(np.nan_to_num(fr["amplitude"]), axis=1)
    c = np.cumsum(P)
    if c[-1] <= 0:
        return float(fr["f_hz"][-1])
    f = float(fr["f_hz"][min(int(np.searchsorted(c, fraction * c[-1])), c.size - 1)])
    return min(float(fr["f_hz"][-1]), max(floor_hz, 1.2 * f))


def _pulse_window(smap, particles, before=0.15e-3, after=0.35e-3):
    """A time window around the leading pulse passing ``particles``: ``before`` (s) the first
    peak to ``after`` the last, within the map."""
    m = smap.mean()
    peaks = []
    for p in particles:
        i = np.flatnonzero(smap.particles == p)
        if i.size:
            peaks.append(_peak_time(smap.t, m[i[0]]))
    peaks = [p for p in peaks if np.isfinite(p)]
    if not peaks:
        return None
    lo = max(float(smap.t[0]), min(peaks) - before)
    hi = min(float(smap.t[-1]), max(peaks) + after)
    return (lo, hi) if hi > lo else None


def _machine():
    return f"{platform.python_implementation()} {platform.python_version()} on {platform.system()} ({os.cpu_count()} CPUs)"
