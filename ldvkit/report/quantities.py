"""The report's analysis orchestration: which analyses run on a surface map, on which particles,
and what is noted when one cannot be done.

:func:`compute_quantities` runs :mod:`ldvkit.analysis` on a measured or simulated map and returns a
:class:`Quantities`; an analysis that cannot be done on this map raises
:class:`ldvkit.analysis.AnalysisError`, which becomes a note here (any other error is a bug or a bad
argument and propagates). :func:`simulate_chain` runs the bundled simulator for the described chain.
The physics policy (how many particles the leading-pulse energy sums) lives in
:func:`ldvkit.analysis.pulse_energy_particles`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import sim

from .. import analysis
from .._deprecation import warn_deprecated
from .._stats import nan_stats
from ..analysis import AnalysisError, leading_pulse_energy, pulse_energy_particles, release_plans
from .._blocks import map_view
from ..surface import SurfaceMap

__all__ = ["Quantities", "compute_quantities", "choose_runs", "longest_run", "energy_window", "simulate_chain",
           "sim_on_grid", "report_fit", "pick_overlay_particles", "pick_triplet"]


@dataclass
class Quantities:
    """The physics the report shows for one surface map (all SI; NaN where undefined).

    Attributes
    ----------
    energy : dict
        ``{t_s, mean, std, n}``: leading-pulse energy / nominal E0 over repetitions (ddof=1).
    frequency : dict or None
        ``{f_hz, particles, power (n_f, n_p)}``: power spectral density, (m/s)^2/Hz.
    wavenumber : dict
        mode (``"mixed"``, ``"heavy"``, ``"light"``) -> ``{t_s, k, power (n_k, n_t)}``: power spectral density, (m/s)^2 per rad/particle.
    pulse_speed_m_s : float, m/s
    pulse_speed_profile : dict
        ``{particle, speed_m_s}``.
    wavelength_particles : float
        Solitary-wave width (n + 1 rule), particles.
    notes : list of str
        What could not be computed, and why.
    runs : dict
        Particle range (first, last) each analysis used (:func:`choose_runs`).
    pulse_speed_stderr_m_s : float, m/s
        Standard error of the fitted pulse speed.
    wavelength_std_particles : float
        Standard deviation of the width over the frames counted (``wavelength_frames`` of them).
    leading_pulse : dict
        ``{particle, arrival_s, arrival_std_s, peak_velocity_m_s}``: the leading pulse's arrival and peak
        velocity per particle of the speed fit, means over repetitions (the arrival's std, ddof=1, NaN
        with one repetition; NaN where not found); the physics checks
        compare them with the model (:mod:`ldvkit.report.checks`).
    """

    energy: dict
    frequency: dict | None = None
    wavenumber: dict = field(default_factory=dict)
    pulse_speed_m_s: float = float("nan")
    pulse_speed_profile: dict = field(default_factory=lambda: {"particle": [], "speed_m_s": []})
    wavelength_particles: float = float("nan")
    notes: list = field(default_factory=list)
    runs: dict = field(default_factory=dict)
    pulse_speed_stderr_m_s: float = float("nan")
    wavelength_std_particles: float = float("nan")
    wavelength_frames: int = 0
    leading_pulse: dict = field(default_factory=lambda: {"particle": [], "arrival_s": [], "peak_velocity_m_s": []})


def _nan_energy(smap):
    n = smap.t.size
    return {"t_s": smap.t.copy(), "mean": np.full(n, np.nan), "std": np.full(n, np.nan), "n": np.zeros(n, int)}


def choose_runs(smap) -> dict:
    """Particle ranges (first, last) each analysis uses: the longest run of consecutive particles with
    data long enough for it (None where there is none).  Keys ``energy``, ``spectra``, ``waves``."""
    window = pulse_energy_particles(smap)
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

    Memory: every analysis works through the map in bounded blocks (:mod:`ldvkit._blocks`), a
    particle range is a view of the map (:func:`_particle_range`; :meth:`SurfaceMap.select` would copy), and
    the FFTW plans cached by the spectra (which hold arrays) are released after them
    (:func:`ldvkit.analysis.release_plans`): beyond ``smap`` the stage holds its outputs
    (``frequency`` ``(n_f, n_p)``, ``wavenumber`` ``(n_k, <= MAX_WAVENUMBER_FRAMES)`` per mode) and a few
    tens of MB of temporaries.
    """
    notes = []
    own = runs is None
    runs = choose_runs(smap) if own else runs
    full = (int(smap.particles[0]), int(smap.particles[-1]))

    def attempt(label, fn):
        try:
            return fn()
        except (AnalysisError, np.linalg.LinAlgError) as e:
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
        return run, (smap if run == full else _particle_range(smap, run))

    window = pulse_energy_particles(smap)
    run, sel = view("energy", "leading-pulse energy", window + 2)
    en = None if sel is None else attempt("leading-pulse energy",
                                          lambda: analysis.leading_pulse_energy(sel, n_particles=window))
    energy = _nan_energy(smap) if en is None else {"t_s": en.t_s, "mean": en.mean, "std": en.std, "n": en.n,
                                                   "window": en.n_particles,
                                                   "centre": nan_stats(en.centre, axis=0)[0]}
    if en is not None:
        notes += _energy_repetition_notes(what, sel, en)
    q = Quantities(energy=energy, notes=notes)
    fr = attempt("frequency map", lambda: analysis.frequency_map(smap))
    release_plans()             # the FFTW plans of the spectra's block shapes hold arrays; not reused here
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
                         lambda: analysis.wavenumber_map(sel, mode=mode, nfft=_wavenumber_nfft(run, mode),
                                                         frame_step=_frame_step(sel)))
            release_plans()
            if wk is not None:
                q.wavenumber[mode] = _wavenumber_dict(wk)
    speed_parts = runs.get("speed")
    if speed_parts is None:
        notes.append(f"{what} pulse speed: not computed (needs 3 particles with data)")
    else:
        sel = smap if speed_parts == full else _particle_range(smap, speed_parts)
        sp = attempt("pulse speed", lambda: analysis.pulse_speed(sel))
        if sp is not None:
            q.pulse_speed_m_s = float(sp["pulse_speed_m_s"])
            q.pulse_speed_stderr_m_s = float(sp["stderr_m_s"])
            tr = sp["track"]
            q.leading_pulse = {"particle": np.asarray(tr.particles), "arrival_s": tr.mean_arrival_s(),
                               "arrival_std_s": nan_stats(tr.arrival_s, axis=0)[1],
                               "peak_velocity_m_s": nan_stats(tr.peak_velocity_m_s, axis=0)[0],
                               "peak_force_N": nan_stats(tr.peak_force_N, axis=0)[0]}
            prof = sp["pulse_speed_profile"]
            q.pulse_speed_profile = {"particle": np.asarray(prof["particle"]),
                                     "speed_m_s": np.asarray(prof["speed_m_s"])}
    run, sel = view("waves", "solitary-wave width", 3)
    if sel is not None:
        w = attempt("solitary-wave width", lambda: analysis.solitary_wave_width(sel))
        if w is not None:
            q.wavelength_particles = float(w["wavelength_particles"])
            q.wavelength_std_particles = float(w["std"])
            q.wavelength_frames = int(w["n_frames"])
    q.runs = runs
    return q


def _particle_range(smap, run):
    """``smap.select(particles=run)`` for a (first, last) range, as views of ``smap``'s arrays (no copy of ``v``).

    The particles in the range are one slice of the map when its particle numbers increase (a stitched or
    simulated map's do); the Hertz coefficients are copied (n_p values) so a jump in particle numbers gets
    NaN, as :meth:`SurfaceMap.select` gives it. Otherwise the selection itself.
    """
    p = smap.particles
    pos = np.flatnonzero((p >= run[0]) & (p <= run[1]))
    if pos.size == 0 or np.any(np.diff(p) <= 0) or pos[-1] - pos[0] + 1 != pos.size:
        return smap.select(particles=run)
    out = map_view(smap, None, int(pos[0]), int(pos[-1]) + 1)
    if out.bead_beta is not None:
        out.bead_beta = out.bead_beta.copy()
        out.bead_beta[np.diff(out.particles) != 1] = np.nan
    return out


def _energy_repetition_notes(what, sel, en) -> list[str]:
    """Say where the energy curve has no error bar (n < 2) and why it is empty when n = 0 everywhere."""
    n = np.asarray(en.n)
    if n.size == 0:
        return []
    if n.max() == 0:
        gaps = []
        for i, rep in enumerate(sel.repetitions):
            lack = [int(p) for p, m in zip(sel.particles, sel.missing[i]) if m]
            if lack:
                gaps.append(f"repetition {int(rep)} lacks particle{'s' if len(lack) > 1 else ''} "
                            f"{', '.join(map(str, lack[:6]))}{', ...' if len(lack) > 6 else ''}")
        why = ("; ".join(gaps[:4]) + ("; ..." if len(gaps) > 4 else "")) if gaps else \
            "the leading pulse was never found clear of the map's last particle"
        return [f"{what} leading-pulse energy: undefined at every time: it sums {en.n_particles} consecutive "
                f"particles of one repetition around the leading pulse, and every such window holds a gap ({why})"]
    one = (n == 1)
    if one.any() and n.max() >= 2:
        return [f"{what} leading-pulse energy: {int(one.sum())} time(s) rest on one repetition only: no error bar "
                f"there (std null in summary.json, a dotted line in the figure)"]
    if n.max() == 1:
        return [f"{what} leading-pulse energy: one repetition only: no error bars (std null in summary.json)"]
    return []


def energy_window(smap) -> int:
    """Deprecated alias of :func:`ldvkit.analysis.pulse_energy_particles` (the 7 / 9 particle rule)."""
    warn_deprecated("ldvkit.report.quantities.energy_window(smap)", "ldvkit.analysis.pulse_energy_particles(smap)")
    return pulse_energy_particles(smap)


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


#: Time frames of a wavenumber map figure, at most (a figure ~900 px wide shows no more; a long record at a
#: high sample rate would otherwise hold nfft x n_t values per sub-lattice).
MAX_WAVENUMBER_FRAMES = 2500


def _frame_step(smap) -> int:
    """Every how many samples a wavenumber map frame is taken (1 up to :data:`MAX_WAVENUMBER_FRAMES`)."""
    return max(1, int(np.ceil(smap.n_t / MAX_WAVENUMBER_FRAMES)))


def _frequency_dict(fr, smap):
    f, P = np.asarray(fr[0]), np.asarray(fr[1])         # P: (n_p, n_f)
    return {"f_hz": f, "particles": np.asarray(smap.particles), "power": P.T}


def _wavenumber_dict(wk):
    t, k, P = wk[0], wk[1], wk[2]                        # P: (n_k, n_t)
    return {"t_s": np.asarray(t), "k": np.asarray(k), "power": np.asarray(P)}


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
    res = sim.simulate(chain, t_end=float(t_end), striker=sim.Striker(velocity=float(v0), radius=float(striker_radius_m)),
                       sample_rate=float(sample_rate))
    return SurfaceMap.from_result(res)


def sim_on_grid(sim_map, t):
    """``sim_map`` with its velocities linearly interpolated onto the time grid ``t`` (s)."""
    if sim_map.t.size == t.size and np.allclose(sim_map.t, t, rtol=0, atol=1e-12):
        return sim_map
    v = np.empty((1, sim_map.n_p, t.size))
    for i in range(sim_map.n_p):
        # at rest before the impact; NaN past the end of the simulation
        v[0, i] = np.interp(t, sim_map.t, sim_map.v[0, i], left=0.0, right=np.nan)
    return SurfaceMap(t, sim_map.particles, v, sim_map.positions_m, sim_map.masses_kg, sim_map.heavy,
                      sim_map.striker_velocity_m_s, sim_map.v0_nominal, sim_map.striker_mass_kg, sim_map.bead_beta,
                      sim_map.stitching, sim_map.repetitions, sim_map.chain, dict(sim_map.provenance))


def report_fit(folder, law, smap, *, jobs=1):
    """The fit ``ldvkit report --fit LAW`` adds (:func:`ldvkit.fit.run.compute` on the folder): fit.json's
    content, the fitted simulation on the report's map grid and its leading-pulse energy.

    Parameters
    ----------
    folder : path
    law : str
    smap : SurfaceMap
        The report's stitched map (its time grid and particles are those of the fitted map).
    jobs : int

    Returns
    -------
    dict
        ``doc`` (fit.json), ``summary`` (best law, its parameters, the budget: for summary.json), ``label``,
        ``map`` (SurfaceMap, one repetition), ``energy_t_s``, ``energy`` (leading-pulse energy / E0).
    """
    from ..fit.run import compute     # lazy: scipy.optimize and the fit's model load only with --fit
    doc, _data_, _pbs, _res, sims = compute([folder], law=law, jobs=jobs)
    best = doc["best_law"]
    full = sim_on_grid(SurfaceMap.from_result(sims[best]), smap.t)
    span = (int(smap.particles[0]), int(smap.particles[-1]))
    fmap = full.select(particles=span) if (int(full.particles[0]), int(full.particles[-1])) != span else full
    e = leading_pulse_energy(fmap, n_particles=pulse_energy_particles(fmap))
    summary = {"best_law": best, "parameters": doc["laws"][best]["parameters"],
               "chi2_reduced": doc["laws"][best]["chi2_reduced"], "energy_budget": doc["energy_budget"]}
    return {"doc": doc, "summary": summary, "label": f"fitted {best}", "map": fmap, "energy_t_s": e.t_s,
            "energy": e.mean}


def _count(smap) -> np.ndarray:
    """``smap.count()`` (repetitions with a trace, per particle), one repetition at a time: the
    temporaries are one repetition's NaN mask, not the whole map's."""
    return sum((~np.all(np.isnan(smap.v[r]), axis=-1)).astype(int) for r in range(smap.n_rep))


def pick_overlay_particles(smap, n: int = 3) -> list[int]:
    """Up to ``n`` particles spread over the measured range, preferring those with most repetitions."""
    counts = _count(smap)
    have = smap.particles[counts > 0]
    if have.size <= n:
        return [int(p) for p in have]
    idx = np.unique(np.linspace(0, have.size - 1, n).round().astype(int))
    return [int(have[i]) for i in idx]


def pick_triplet(smap) -> int | None:
    """First particle of three successive measured particles, heavy-light-heavy where the chain
    has light particles, nearest the middle of the measured range; None if there is none."""
    have = set(int(p) for p, c in zip(smap.particles, _count(smap)) if c > 0)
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
