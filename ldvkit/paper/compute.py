"""The computations behind the paper's figures, as picklable top-level functions (one task each).

Each task returns plain numpy arrays and numbers (small: what the figures and claims need), so
it can run in a process pool or on a dask worker.  Metric functions with the sweep engine's
signature ``(result, point) -> dict`` are defined here too (:func:`lead_ratio_metric`,
:func:`train_metric`): the sweep's built-in metrics measure E_lead at one particle with a
7-particle window, which the scan below cannot use (see :func:`lead_ratio_metric`).
"""
from __future__ import annotations

import contextlib
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..sweep.metrics import parabolic_vertex

__all__ = ["HEAVY_RADIUS_M", "energy_by_particle", "case_run", "lead_ratio_metric", "scan_metric",
           "train_metric", "striker_train_metric", "striker_map", "width_run", "synth_width", "measured_run",
           "analytic_width", "dimer_dispersion_factor"]

#: Heavy bead radius of every chain of the paper, m.
HEAVY_RADIUS_M = 9.525e-3


@contextlib.contextmanager
def _silenced():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _quiet():
    """A context (entered here, closed by the caller's ``__exit__``) that silences the RuntimeWarnings of
    NaN statistics (frames without a pulse, empty means) inside a task."""
    ctx = _silenced()
    ctx.__enter__()
    return ctx


def energy_by_particle(curve, centre, n_p):
    """Leading-pulse energy per particle: the mean of ``curve`` over the times its window is centred there.

    Parameters
    ----------
    curve, centre : ndarray, shape (n_t,)
        E/E0 and the window centre (particle number) of one repetition
        (:class:`ldvkit.analysis.EnergyCurve` ``curves[r]``, ``centre[r]``).
    n_p : int
        Particles of the map.

    Returns
    -------
    particle : ndarray of int, shape (n,)
        Particle numbers the window was centred on at least once.
    energy : ndarray, shape (n,)
        Mean E/E0 while centred there.
    """
    c = np.asarray(centre, dtype=float)
    e = np.asarray(curve, dtype=float)
    ok = np.isfinite(c) & np.isfinite(e)
    idx = c[ok].astype(int)
    s = np.bincount(idx, weights=e[ok], minlength=n_p + 1)
    n = np.bincount(idx, minlength=n_p + 1)
    p = np.flatnonzero(n > 0)
    return p, s[p] / n[p]


def _cell_energy(curve, centre, p):
    """Mean E/E0 over the times the window is centred on particles p - 1 or p (one heavy-light cell)."""
    c = np.asarray(centre, dtype=float)
    sel = (c >= p - 1) & (c <= p) & np.isfinite(curve)
    return float(np.mean(curve[sel])) if sel.any() else float("nan")


def _first_time(centre, t, p):
    """First time the window centre reaches particle ``p`` (NaN if never)."""
    hit = np.flatnonzero(np.nan_to_num(np.asarray(centre, dtype=float), nan=-1) >= p)
    return float(t[hit[0]]) if hit.size else float("nan")


# ------------------------------------------------------------------------------- the four chains
def case_run(case, s):
    """The numerical chain of one paper case (Figs. 2-4): energy, maps, spectra, tail readings.

    Parameters
    ----------
    case : {"AR1", "R1", "AR2", "R2"}
    s : PaperSettings

    Returns
    -------
    dict
        ``energy`` (window, t_s, mean, centre, particle, E_particle), ``surface`` (t_s, particles,
        v: decimated to <= 1200 times), ``inset`` (a zoom at full time resolution), ``freq``
        (f_hz <= 25 kHz, P per particle), ``wavenumber`` (t_s, k, P, one-sided, mixed, whole
        chain, decimated), ``speed_m_s``, ``energy_error``, ``tail`` (peak frequency and
        wavenumber readings used by the claims).
    """
    import sim
    from .. import SurfaceMap, analysis
    ctx = _quiet()
    try:
        res = sim.simulate(sim.paper_chain(case, s.n_beads), t_end=s.t_end_s, dt=s.dt_s, method=s.method,
                           sample_rate=s.sample_rate_hz)
        m = SurfaceMap.from_result(res)
        window = 9 if case == "R1" else 7
        ec = analysis.leading_pulse_energy(m, n_particles=window)
        p, Ep = energy_by_particle(ec.curves[0], ec.centre[0], m.n_p)
        out = {"case": case, "mass_ratio": float(res.chain.masses[1] / res.chain.masses[0]),
               "energy_error": float(res.energy_error()),
               "energy": {"window": window, "t_s": m.t[::10].copy(), "mean": ec.mean[::10].copy(),
                          "centre": ec.centre[0, ::10].copy(), "particle": p, "E_particle": Ep}}
        n_show = min(s.shown_particles, m.n_p)
        t_show = _first_time(ec.centre[0], m.t, n_show - 4)
        t_show = min(m.t[-1], 1.1 * t_show) if np.isfinite(t_show) else m.t[-1]
        keep = m.t <= t_show
        step = max(1, int(math.ceil(keep.sum() / 1200)))
        vv = m.v[0, :n_show][:, keep]
        out["surface"] = {"t_s": m.t[keep][::step].copy(), "particles": m.particles[:n_show].copy(),
                          "v": vv[:, ::step].astype(np.float32)}
        # insets: AR2's train, R1's beating packet after ~80 particles, R2's tail behind the pulse
        out["inset"] = _inset(m, ec.centre[0], case)
        # frequency spectra per particle (Fig. 3 a-c)
        # over the time before the leading pulse reaches the wall (the reflection would mix in)
        t_wall = _first_time(ec.centre[0], m.t, m.n_p - window // 2 - 2)
        t_wall = m.t[-1] if not np.isfinite(t_wall) else t_wall
        f, P = analysis.frequency_map(m.select(particles=(1, n_show)), t_window=(0.0, t_wall))
        fk = f <= 25e3
        out["freq"] = {"f_hz": f[fk].copy(), "P": P[:, fk].astype(np.float32), "particles": m.particles[:n_show].copy()}
        band = (f >= 3e3) & (f <= 30e3)
        rows = (m.particles[:n_show] >= 20) & (m.particles[:n_show] <= 80)
        mean_tail = np.mean(P[rows][:, band], axis=0)
        f_tail = float(f[band][np.argmax(mean_tail)])
        # wavenumber spectra over time (Fig. 3 d-f), mixed heavy and light particles, whole chain
        step_k = max(1, int(math.ceil(m.n_t / 1500)))
        tk = m.t[::step_k]
        k, Pk = analysis.wavenumber_spectrum(m.v[0][:, ::step_k], mode="mixed", heavy=m.heavy, axis=0,
                                             return_onesided=True, nfft=4 * m.n_p)
        out["wavenumber"] = {"t_s": tk.copy(), "k": k.copy(), "P": Pk.astype(np.float32), "t_wall_s": float(t_wall)}
        # the tail's wavenumber: time-averaged mixed spectrum while the pulse runs from particle 40 to the wall
        t40 = _first_time(ec.centre[0], m.t, 40)
        tw = (tk >= (t40 if np.isfinite(t40) else 0.0)) & (tk <= t_wall)
        Pavg = np.mean(Pk[:, tw], axis=1) if tw.any() else np.full(k.size, np.nan)
        out["tail"] = {"f_peak_hz": f_tail, "f_band_hz": [3e3, 30e3], "f_particles": [20, 80],
                       "f_mean_spectrum": mean_tail.astype(np.float32), "f_hz": f[band].copy(),
                       "k": k.copy(), "P_k_avg": Pavg, "t_avg_s": [float(t40), float(t_wall)]}
        # leading-pulse speed: first arrival of the tracked peak at particles 20..min(280, n - 20)
        ps = np.arange(20, min(280, m.n_p - 20) + 1)
        ta = np.array([_first_time(ec.centre[0], m.t, q) for q in ps])
        ok = np.isfinite(ta)
        out["speed_m_s"] = (float(1.0 / np.polyfit(m.positions_m[ps[ok] - 1], ta[ok], 1)[0]) if ok.sum() >= 3
                            else float("nan"))
        return out
    finally:
        ctx.__exit__(None, None, None)


def _inset(m, centre, case):
    """A zoom of the map: AR2's train (particles 40..100), R1's beating packet (70..130), R2's tail.

    R2's zoom ends when the leading pulse reaches particle ``p1`` (140, or the chain's end) and
    spans the 130 particles behind it: the regular tail (I) just behind the pulse, the irregular
    one (II) further back.  Time decimated to <= 800 samples.
    """
    n = m.n_p
    if case == "R2":
        p1 = min(140, n - 6)
        p0 = max(1, p1 - 130)
        t1 = _first_time(centre, m.t, p1)
        t1 = m.t[-1] if not np.isfinite(t1) else t1
        t0 = max(0.0, t1 - 1.6e-3)
    else:
        p0, p1 = {"R1": (70, 130)}.get(case, (40, 100))
        p1 = min(p1, n)
        p0 = min(p0, p1 - 10)
        t0 = _first_time(centre, m.t, p0)
        t1 = _first_time(centre, m.t, p1 - 2)
        t0 = 0.0 if not np.isfinite(t0) else max(0.0, t0 - 0.8e-3)
        t1 = m.t[-1] if not np.isfinite(t1) else min(m.t[-1], t1 + 0.1e-3)
    sel = (m.t >= t0) & (m.t <= t1)
    step = max(1, int(math.ceil(sel.sum() / 800)))
    return {"t_s": m.t[sel][::step].copy(), "particles": m.particles[p0 - 1:p1].copy(),
            "v": m.v[0, p0 - 1:p1][:, sel][:, ::step].astype(np.float32), "lead_particle": int(p1)}


# ------------------------------------------------------------------------------- mass-ratio scan
def lead_ratio_metric(result, point=None, *, particles=(40, 120), window=11):
    """Sweep metric: fraction of the leading-pulse energy kept from particle P1 to P2.

    ``E_lead`` is the leading-pulse energy (E/E0, E0 = 1/2 M0 v0^2): the energy of the ``window``
    particles centred on the leading velocity peak, tracked as in
    :func:`ldvkit.analysis.leading_pulse_energy` (:func:`ldvkit.analysis.leading_peak`), averaged
    over the times the window is centred on the heavy-light cell ``(P - 1, P)``.  The particle
    energies are the simulation's exact ones (:meth:`sim.Result.particle_energy`, from the
    displacements; the map-based analysis integrates velocities).  The metric is
    ``lead_ratio = E_lead(P2) / E_lead(P1)``: 1 at an anti-resonance (no shedding).

    Parameters
    ----------
    result : sim.Result
        Struck at bead 1.
    point : mapping, optional
        The sweep point (unused: the signature of a sweep metric).
    particles : (int, int)
        P1 < P2, even (light) particles.
    window : int
        Odd number of particles summed.  11, not the paper's 7: near the small anti-resonances
        the solitary wave is ~10 particles wide, a 7-particle window clips it, and the clipped
        share changes with the pulse's position between particles (noise of ~5e-4 in the ratio,
        more than the shedding near AR5..AR8); with 11 the ratio is reproducible to ~1e-5.

    Returns
    -------
    dict
        ``{"E_lead_a": E_lead(P1), "E_lead_b": E_lead(P2), "lead_ratio": ratio}`` (NaN when the
        pulse did not reach P2).
    """
    from ..analysis import leading_peak
    v = np.asarray(result.v, dtype=float)
    idx = leading_peak(v, fraction=0.3)                      # (n_t,), 0-based
    E = result.particle_energy() / (0.5 * result.striker.mass * result.striker.velocity ** 2)
    h = window // 2
    n_b = v.shape[0]
    vals = []
    for p in particles:
        # particle numbers p - 1, p are indices p - 2, p - 1
        ts = np.flatnonzero((idx >= p - 2) & (idx <= p - 1) & (idx + h < n_b - 1))
        if ts.size == 0:
            vals.append(float("nan"))
            continue
        tot = [E[max(0, i - h):i + h + 1, j].sum() for i, j in zip(idx[ts], ts)]
        vals.append(float(np.mean(tot)))
    a, b = vals
    return {"E_lead_a": a, "E_lead_b": b, "lead_ratio": b / a if a > 0 else float("nan")}


# ------------------------------------------------------------------------------- striker scan
def train_metric(result, point=None, *, contact=100, threshold_N=0.2, speed_span=100):
    """Sweep metric: the solitary-wave train at one contact, before the wall reflection returns.

    Parameters
    ----------
    result : sim.Result
        A chain struck at bead 1, with a right wall.
    point : mapping, optional
        Unused (sweep metric signature).
    contact : int
        Measuring contact: between beads ``contact`` and ``contact + 1``.
    threshold_N : float, N
        Peaks of the contact force above this count as pulses (supplement Fig. 7: 0.2 N).
    speed_span : int
        The leading pulse's speed and peak force are measured over contacts ``contact ..
        contact + speed_span``.

    Returns
    -------
    dict
        ``peak_forces_N`` (ndarray, largest first in time order), ``n_pulses``, ``t_cut_s`` (the
        wall reflection's estimated return), ``lead_force_N`` (mean peak force of the leading pulse
        over the speed span), ``lead_speed_m_s``.

    Notes
    -----
    Column ``c`` of ``result.forces()`` is the contact between beads c and c + 1 (column 0 is the
    striker's).  The reflection is taken to return at ``t_wall + (t_wall - t_c)``, with
    ``t_c``, ``t_wall`` the times the force first exceeds the threshold at the measuring contact
    and at the wall (the leading pulse runs back at about its own speed); peaks after that are
    not counted.
    """
    from scipy.signal import find_peaks
    F = result.forces()                 # (n_contacts, n_t): striker-bead 1, bead 1-2, ..., bead N-wall
    t = result.t
    n_b = result.chain.n_beads
    fc = F[contact]
    fw = F[-1]
    above_c = np.flatnonzero(fc > threshold_N)
    above_w = np.flatnonzero(fw > threshold_N)
    if above_c.size == 0:
        return {"peak_forces_N": np.zeros(0), "n_pulses": 0, "t_cut_s": float("nan"),
                "lead_force_N": float("nan"), "lead_speed_m_s": float("nan")}
    t_c = t[above_c[0]]
    t_cut = (2 * t[above_w[0]] - t_c) if above_w.size else t[-1]
    keep = t < t_cut
    pk, props = find_peaks(fc[keep], height=threshold_N)
    peaks = props["peak_heights"]
    # leading pulse: first peak at each contact of the span
    hi = min(contact + speed_span, n_b - 2)
    pos = np.concatenate([[0.0], result.chain.positions])       # x of contact c ~ between beads c and c+1
    tp, fp, xp = [], [], []
    for c in range(contact, hi + 1):
        fcc = F[c]
        j = np.flatnonzero(fcc > 0.5 * np.max(fcc[keep]) if keep.any() else fcc > threshold_N)
        if j.size == 0:
            continue
        j0 = j[0]
        j1 = j0
        while j1 + 1 < fcc.size and fcc[j1 + 1] >= fcc[j1]:
            j1 += 1
        # parabolic peak time (j1 is a local maximum, so the vertex lies within half a sample)
        off = parabolic_vertex(fcc[j1 - 1], fcc[j1], fcc[j1 + 1])[0] if 0 < j1 < fcc.size - 1 else 0.0
        tp.append(t[j1] + off * (t[1] - t[0]))
        fp.append(fcc[j1])
        xp.append(0.5 * (pos[c] + pos[c + 1]) if c + 1 < pos.size else pos[c])
    V = float("nan")
    if len(tp) >= 3:
        V = float(1.0 / np.polyfit(np.asarray(xp), np.asarray(tp), 1)[0])
    return {"peak_forces_N": np.asarray(peaks, dtype=float), "n_pulses": int(peaks.size), "t_cut_s": float(t_cut),
            "lead_force_N": float(np.mean(fp)) if fp else float("nan"), "lead_speed_m_s": V}


def striker_map(ratio, s):
    """Surface map (particles 1..100, decimated) of AR2 struck by a striker of mass ratio ``ratio`` (Fig. S7 b)."""
    import sim
    from .. import SurfaceMap
    ch = sim.paper_chain("AR2", s.striker_beads)
    rs = HEAVY_RADIUS_M * float(ratio) ** (1.0 / 3.0)
    t_end = min(s.striker_t_end_s, 4e-3)
    res = sim.simulate(ch, t_end=t_end, striker=sim.Striker(0.94, radius=rs), dt=s.dt_s, method=s.method)
    m = SurfaceMap.from_result(res, particles=np.arange(1, min(100, ch.n_beads) + 1))
    step = max(1, int(math.ceil(m.n_t / 1000)))
    return {"t_s": m.t[::step].copy(), "particles": m.particles.copy(), "v": m.v[0][:, ::step].astype(np.float32),
            "striker_mass_ratio": float(ratio)}


# ------------------------------------------------------------------------------- widths
def dimer_dispersion_factor(e):
    """D(e) = 4 (1 - e + e^2) / (1 + e)^2: the dimer's long-wavelength dispersion over the homogeneous chain's.

    Expanding the acoustic branch of a linear dimer (masses M, eM, one spring constant, spacing a)
    gives ``w^2 = c^2 k^2 [1 - (k a)^2 (1 - e + e^2) / (3 (1 + e)^2)]``; the homogeneous chain has
    ``1/12`` in place of the fraction, so the ratio is D (1 at e = 1, 4 as e -> 0).
    """
    e = np.asarray(e, dtype=float)
    return 4.0 * (1.0 - e + e * e) / (1.0 + e) ** 2


def analytic_width(e):
    """Long-wavelength width of the dimer's solitary wave, particles: 4.97 sqrt(D(e)).

    Nesterenko's compacton ``cos^4`` has support ``5 pi / sqrt(10) = 4.967`` particles in the
    homogeneous chain; the width scales with the square root of the dispersion coefficient,
    hence ``4.97 sqrt(D)``: 4.97 at e = 1, 9.93 as e -> 0.
    """
    return 5.0 * math.pi / math.sqrt(10.0) * np.sqrt(dimer_dispersion_factor(e))


def width_run(mass_ratio, label, s):
    """Simulated solitary-wave width (n + 1 rule at 0.1 % of the peak) of a dimer chain of this mass ratio."""
    import sim
    from .. import SurfaceMap, analysis
    ctx = _quiet()
    try:
        ch = sim.diatomic_chain(s.width_beads, HEAVY_RADIUS_M, mass_ratio=float(mass_ratio))
        # time for the pulse to reach the last counted particle: ~ 25 us per particle at 0.94 m/s, with margin
        t_end = 32e-6 * (s.width_particles[1] + 15)
        res = sim.simulate(ch, t_end=t_end, dt=1.25e-7, method="rkn4")
        m = SurfaceMap.from_result(res)
        w = analysis.solitary_wave_width(m, threshold=1e-3, particles=tuple(s.width_particles))
        return {"label": label, "mass_ratio": float(mass_ratio), "width": float(w.wavelength_particles),
                "std": float(w.std), "n_frames": int(w.n_frames)}
    finally:
        ctx.__exit__(None, None, None)


def _pipeline(folder):
    """The report's pipeline without its page: read -> align (Hertz onset) -> stitch (rescaled)."""
    from .. import align, io, stitch
    shots = io.read_folder(folder, progress=False)
    if len(shots.shots) == 0:
        raise ValueError(f"{folder}: no shot could be read")
    processed = align.process(shots, method="hertz")
    smap = stitch.stitch(processed, shots.experiment)
    n_rej = sum(1 for r in processed.records if r["status"] == "rejected")
    return shots, smap, n_rej


def synth_width(mass_ratio, label, s, seed):
    """Width from a synthetic experiment (``ldvkit synth`` folder) of a dimer chain, through the report pipeline.

    The folder is written to a temporary directory and removed afterwards.  Returns the width
    (mean over frames, as ``summary.json``'s ``wavelength_particles``), the scatter as the
    standard deviation over repetitions of each repetition's mean width, and the frame std.
    """
    import sim
    from .. import analysis, synth
    ctx = _quiet()
    try:
        ch = sim.diatomic_chain(s.synth_beads, HEAVY_RADIUS_M, mass_ratio=float(mass_ratio))
        with tempfile.TemporaryDirectory(prefix="ldvkit-paper-") as tmp:
            folder = synth.make_folder(ch, Path(tmp) / label, repetitions=s.synth_repetitions, seed=seed)
            _, smap, n_rej = _pipeline(folder)
        w = analysis.solitary_wave_width(smap, particles=tuple(s.synth_particles))
        per_rep = np.array([np.nanmean(r) if np.isfinite(r).any() else np.nan for r in w.widths])
        per_rep = per_rep[np.isfinite(per_rep)]
        return {"label": label, "mass_ratio": float(mass_ratio), "width": float(w.wavelength_particles),
                "std_frames": float(w.std), "std_repetitions": float(np.std(per_rep, ddof=1)) if per_rep.size > 1
                else float("nan"), "per_repetition": per_rep, "n_frames": int(w.n_frames), "n_rejected": n_rej}
    finally:
        ctx.__exit__(None, None, None)


# ------------------------------------------------------------------------------- measured data
def measured_run(folder, case):
    """Measured (shot folder) vs numerical leading-pulse energy and traces on the experimental chain.

    Parameters
    ----------
    folder : path
        A shot folder of one of the paper's chains.
    case : str
        Its case (the energy window is 9 particles for R1, else 7).

    Returns
    -------
    dict
        ``energy`` (t_s, mean, std, n), ``sim_energy`` (t_s, E), ``map`` (t_s, particles, mean v),
        ``triplet`` (first particle, measured mean/std and numerical traces of three particles),
        ``n_shots``, ``n_rejected``, ``chain`` text.
    """
    import sim
    from .. import SurfaceMap, analysis
    ctx = _quiet()
    try:
        shots, smap, n_rej = _pipeline(folder)
        ex = shots.experiment
        window = 9 if case == "R1" else 7
        ec = analysis.leading_pulse_energy(smap, n_particles=window)
        chain = ex.chain.to_sim()
        res = sim.simulate(chain, t_end=max(float(smap.t[-1]), 1e-4) + 1e-5,
                           striker=sim.Striker(ex.striker.velocity_m_s, radius=ex.striker.radius_m))
        sm = SurfaceMap.from_result(res)
        es = analysis.leading_pulse_energy(sm, n_particles=window)
        # a heavy-light-heavy triplet in the middle of the chain
        n = int(smap.particles[-1])
        first = max(1, n // 2 - 1)
        if first % 2 == 0:
            first += 1
        trip = {"first": first, "t_s": smap.t.copy(), "sim_t_s": sm.t.copy()}
        mean, std = smap.mean(), smap.std(ddof=1)
        for k in range(3):
            p = first + k
            i = int(np.flatnonzero(smap.particles == p)[0])
            trip[f"measured_{k}"] = mean[i].copy()
            trip[f"measured_std_{k}"] = std[i].copy()
            trip[f"sim_{k}"] = sm.v[0, p - 1].copy()
            trip[f"heavy_{k}"] = bool(smap.heavy[i])
        return {"case": case, "window": window, "n_shots": len(shots.shots), "n_rejected": n_rej,
                "n_rep": int(smap.n_rep),
                "energy": {"t_s": ec.t_s.copy(), "mean": ec.mean.copy(), "std": ec.std.copy(), "n": ec.n.copy()},
                "sim_energy": {"t_s": es.t_s.copy(), "E": es.mean.copy()},
                "map": {"t_s": smap.t.copy(), "particles": smap.particles.copy(), "v": mean.astype(np.float32)},
                "triplet": trip, "folder": str(folder)}
    finally:
        ctx.__exit__(None, None, None)


# ------------------------------------------------------------------------------- sweep metrics
def scan_metric(result, point=None):
    """Sweep metric of the mass-ratio scan: :func:`lead_ratio_metric` with P1 = 40, P2 = 120, 11 particles."""
    return lead_ratio_metric(result, point, particles=(40, 120), window=11)


def striker_train_metric(result, point=None):
    """Sweep metric of the striker scan: :func:`train_metric` at contact ``n_beads // 3`` (300 beads: 100-101)."""
    n = result.chain.n_beads
    c = n // 3
    return train_metric(result, point, contact=c, speed_span=min(100, n - c - 20))
