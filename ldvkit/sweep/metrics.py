"""Sweep metrics: named functions ``(result, point) -> dict`` computed in the worker from a ``sim.Result``.

A metric returns a dict whose scalar values become columns of ``sweep.csv`` and whose array
values are stored per point in ``runs.h5``. The built-in metrics (:data:`METRICS`):

``energy_error``
    ``max |E(t) - E(0)| / E(0)`` of the run (total energy, every contact's full potential).
``E_lead``
    ``E_lead_p{P}`` for each P of the point's ``energy_at``: the leading-pulse energy E/E0, the
    energy of the 7 particles centred on particle P (:func:`ldvkit.analysis.pulse_energy_at` with
    :data:`ldvkit.analysis.N_PARTICLES`; contact potential split between partners,
    ``sim.Result.particle_energy``), at the sample of P's first-passage velocity peak,
    normalised by ``E0 = 1/2 M0 v0^2`` (the striker's kinetic energy, ``sim.Result.E0``).
``speed_m_s``
    Leading-pulse speed, m/s: the report's fit (:func:`ldvkit.analysis.arrival_speed`) of the
    first-passage half-maximum arrivals (:func:`ldvkit.analysis.first_passage`, arrival
    :data:`ldvkit.analysis.ARRIVAL`) against bead positions, for the beads between 20 % and 80 % of
    the chain that the leading pulse has passed: ``ldvkit.analysis.pulse_speed`` of the same beads
    gives the same number (README, "Which pulse speed").
``width_particles``
    Solitary-wave width by the supplement's n + 1 rule at 0.1 % of the peak velocity
    (:func:`ldvkit.analysis.solitary_wave_width`), mean over the frames in which the pulse is in the
    middle half of the chain (the part of it the pulse has passed).
``n_pulses``
    Number of peaks of the solitary-wave train above 0.2 N at the contact at 3/4 of the chain,
    counted until the leading pulse's wall reflection can return there; the peak forces themselves
    go to ``runs.h5`` as ``peak_forces_N`` (supplement Fig. 7(a)).

What a metric may use (issue 21): a bead counts as *passed* when the tracked leading peak has moved more
than two beads beyond it inside the *horizon*: the record, or with ``point.horizon`` the part of it that
every point of the point's ``v0`` axis covers (the runner sets it, so a Hertz-rescaled ``v0`` axis uses
the same beads at every point and its speeds scale exactly as ``v0^(1/5)``). ``speed_m_s`` and
``width_particles`` use only passed beads of their range, ``E_lead_p{P}`` needs P passed and
``n_pulses`` needs its contact passed and its counting window inside the horizon. The beads each column
used are returned under :data:`BEADS_KEY` (``{column: [first, last]}``, 1-based) and the reason of a NaN
under :data:`NOTES_KEY` (``{column: reason}``); the runner writes both to ``sweep.json``.

User metrics are module-level (picklable) functions of the same signature, passed to
:func:`ldvkit.sweep.run` by object or registered by name with :func:`register_metric`. The paper's scans
(``ldvkit paper``) use :func:`scan_metric` (the kept fraction ``E_lead(120) / E_lead(40)``, 11 particles,
:func:`lead_ratio_metric`) and :func:`striker_train_metric` (:func:`train_metric`), defined here and not
registered.
"""
from __future__ import annotations

import math
import weakref

import numpy as np

import sim

from ..analysis import (ARRIVAL, N_PARTICLES, arrival_speed, leading_peak, nesterenko_speed, parabolic_vertex,
                        pulse_energy_at, solitary_wave_width)
from ..analysis import first_passage as _first_passage
from ..surface import SurfaceMap

__all__ = ["METRICS", "DEFAULT_METRICS", "register_metric", "resolve_metrics", "metric_name", "first_passage",
           "default_t_end", "share_rescaled", "FORCE_THRESHOLD_N", "WIDTH_THRESHOLD", "passed_beads", "BEADS_KEY",
           "NOTES_KEY", "record_needs", "passage", "lead_ratio_metric", "scan_metric", "train_metric",
           "striker_train_metric"]

#: Peak-force threshold of the solitary-wave train (supplement IV), N.
FORCE_THRESHOLD_N = 0.2
#: Velocity threshold of the n + 1 width rule, fraction of the peak velocity (supplement V).
WIDTH_THRESHOLD = 1e-3

#: Key of a metric's dict holding ``{column: [first bead, last bead]}`` (1-based, inclusive): what it used.
BEADS_KEY = "_beads"
#: Key of a metric's dict holding ``{column: reason}`` for each column it left NaN.
NOTES_KEY = "_notes"

_CACHE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _cached(result, key, fn):
    d = _CACHE.setdefault(result, {})
    if key not in d:
        d[key] = fn()
    return d[key]


def passage(result):
    """The leading pulse's first passage at every bead of `result` (:func:`ldvkit.analysis.first_passage`), cached.

    The leading (front-most) peak is tracked along the chain with
    :func:`ldvkit.analysis.leading_peak` (30 % of the largest velocity along the chain); bead j's first
    passage is the interval in which the tracked peak is within two beads of it: its peak is the largest
    velocity there (time and value refined by a parabola), its arrival the half-maximum crossing of the
    leading edge.

    Parameters
    ----------
    result : sim.Result

    Returns
    -------
    ldvkit.analysis.FirstPassage
    """
    return _cached(result, "first_passage", lambda: _first_passage(np.asarray(result.v, dtype=float), result.t,
                                                                   dt=1.0 / result.sample_rate, fraction=0.3))


def first_passage(result):
    """First-passage velocity peak of every bead: the leading pulse's maximum as it passes (:func:`passage`).

    Parameters
    ----------
    result : sim.Result

    Returns
    -------
    index : ndarray of int, shape (n_beads,)
        Sample of the peak (-1 where the pulse never passed).
    t : ndarray, shape (n_beads,), s
        Refined peak time (NaN where none).
    v : ndarray, shape (n_beads,), m/s
        Refined peak velocity (NaN where none).
    """
    fp = passage(result)
    return fp.index, fp.peak_s, fp.peak


def _horizon_samples(result, point):
    """Samples of `result` the metrics may use: ``t <= point.horizon`` (s), or the whole record."""
    h = getattr(point, "horizon", None)
    if h is None:
        return int(result.n_t)
    return int(min(result.n_t, np.searchsorted(result.t, h * (1 + 1e-9), side="right")))


def passed_beads(result, point=None):
    """Number m of beads (1..m) whose first passage the leading pulse completed inside the horizon.

    Bead j is passed when the tracked leading peak (:func:`first_passage`) is more than two beads beyond
    it at a sample inside the horizon, so the interval in which its first-passage peak is searched lies
    wholly inside it. The horizon is ``t <= point.horizon`` (s; the part of the record that every point of
    the point's ``v0`` axis covers) or, without one, the whole record. The tracked peak only moves
    forward: the passed beads are always 1..m.

    Parameters
    ----------
    result : sim.Result
    point : Point, optional

    Returns
    -------
    int
    """
    end = passage(result).stop                      # sample at which the peak is past bead j + 2 (n_t: never)
    return int(np.searchsorted(end, _horizon_samples(result, point), side="left"))


def _horizon_text(result, point):
    k = _horizon_samples(result, point)
    t = float(result.t[k - 1]) if k > 0 else 0.0
    common = " (the part of the record every point of this v0 axis covers)" if k < result.n_t else ""
    return f"{t:.4g} s{common}"


def energy_error(result, point):
    """``{"energy_error": max |E - E0| / E0}`` of the run (``sim.Result.energy_error``)."""
    return {"energy_error": float(result.energy_error())}


def leading_energy(result, point):
    """``{"E_lead_p{P}": E/E0}`` for each P of ``point.energy_at`` (DESIGN.md's 7-particle recipe).

    :func:`ldvkit.analysis.pulse_energy_at` with ``n_particles=7`` (:data:`ldvkit.analysis.N_PARTICLES`) on
    sim's particle energies at the one sample of P's first-passage peak (``sim.Result.view``: no copy).
    """
    i_pk, _, _ = first_passage(result)
    n = result.chain.n_beads
    m = passed_beads(result, point)
    want = {p: int(i_pk[p - 1]) for p in point.energy_at if 4 <= p <= n - 3 and p <= m and i_pk[p - 1] >= 0}
    out = {f"E_lead_p{p}": float("nan") for p in point.energy_at}
    out[BEADS_KEY] = {f"E_lead_p{p}": [p - 3, p + 3] for p in want}
    notes = {f"E_lead_p{p}": f"the leading pulse passed only beads 1-{m} within {_horizon_text(result, point)}; "
                             f"E_lead_p{p} needs particle {p} passed" for p in point.energy_at if p not in want}
    if notes:
        out[NOTES_KEY] = notes
    if not want:
        return out
    energy = {i: result.view(samples=slice(i, i + 1)).particle_energy()[:, 0] for i in set(want.values())}
    for p, i in want.items():                     # sim's E_n, only at the samples needed
        out[f"E_lead_p{p}"] = float(pulse_energy_at(energy[i], p, n_particles=N_PARTICLES) / result.E0)
    return out


def _contact_force(result, k):
    """Force (N, over time) of the contact between bead k and k + 1 (1-based), by sim's own contact law.

    ``Result.forces`` of the two beads' view (``sim.Result.view``: their motion, not copied; the law, damping
    included), without computing every contact.
    """
    two = result.view(beads=slice(k - 1, k + 1))
    first = int(two.chain.wall_left) + int(two.striker is not None)      # the bead-bead contact's row
    return two.forces(contacts=[first])[0]


def _fit_speed(result, first, last, arrival=ARRIVAL):
    """Leading-pulse speed (m/s) over beads first..last (1-based): :func:`ldvkit.analysis.arrival_speed` of their
    first-passage arrivals (rule `arrival`) against their positions; NaN with fewer than 3 arrivals."""
    sel = slice(first - 1, last)
    return float(arrival_speed(result.chain.positions[sel], passage(result).arrival_s(arrival)[sel])[0])


def pulse_speed(result, point=None):
    """``{"speed_m_s": V}``: the report's speed fit over the passed beads at 20-80 % of the chain.

    :func:`ldvkit.analysis.arrival_speed` of the beads' half-maximum arrivals (:data:`ldvkit.analysis.ARRIVAL`)
    against their positions: the number ``ldvkit.analysis.pulse_speed`` gives on the same beads of the
    simulation's map. Only beads the leading pulse has passed inside the horizon (:func:`passed_beads`) are
    fitted; with fewer than 3 of them the speed is NaN, with the reason under :data:`NOTES_KEY`.
    """
    n = result.chain.n_beads
    a, b = max(int(math.ceil(0.2 * n)), 1), int(math.floor(0.8 * n))
    m = passed_beads(result, point)
    last = min(b, m)

    def compute():
        return _fit_speed(result, a, last)
    V = _cached(result, ("speed", _horizon_samples(result, point)), compute) if last - a + 1 >= 3 else float("nan")
    out = {"speed_m_s": V}
    if np.isfinite(V):
        out[BEADS_KEY] = {"speed_m_s": [a, last]}
    elif last - a + 1 < 3:
        out[NOTES_KEY] = {"speed_m_s": f"the leading pulse passed only beads 1-{m} within "
                                       f"{_horizon_text(result, point)}; the fit needs 3 of beads {a}-{b}"}
    else:
        out[NOTES_KEY] = {"speed_m_s": f"no forward-moving leading peak over beads {a}-{last}"}
    return out


def wave_width(result, point=None):
    """``{"width_particles": n + 1}`` at 0.1 % of the peak, pulse in the middle half of the chain.

    Only the passed part of the middle half (:func:`passed_beads`) is used; NaN, with the reason under
    :data:`NOTES_KEY`, when it spans fewer than 3 beads.
    """
    n = result.chain.n_beads
    lo, hi = n // 4 + 1, (3 * n) // 4
    m = passed_beads(result, point)
    last = min(hi, m)
    w = float("nan")
    if last - lo >= 2:
        w = _cached(result, ("width", _horizon_samples(result, point)), lambda: _width(result, lo, last))
    out = {"width_particles": w}
    if np.isfinite(w):
        out[BEADS_KEY] = {"width_particles": [lo, last]}
    elif last - lo < 2:
        out[NOTES_KEY] = {"width_particles": f"the leading pulse passed only beads 1-{m} within "
                                             f"{_horizon_text(result, point)}; the width needs beads {lo}-{hi}"}
    else:
        out[NOTES_KEY] = {"width_particles": f"no frame with the pulse inside beads {lo}-{last}"}
    return out


def _width(result, lo, hi):
    """Mean n + 1 width while the leading pulse crosses beads lo..hi (1-based; hi passed)."""
    n = result.chain.n_beads
    # only the beads and samples that can matter: the middle half (+ a margin wider than any wave) while the
    # leading pulse crosses it
    _, t_pk, _ = first_passage(result)
    margin = 15
    a, b = max(1, lo - margin), min(n, hi + margin)
    t_lo, t_hi = t_pk[lo - 1], t_pk[hi - 1]
    t_window = (t_lo, t_hi) if np.isfinite(t_lo) and np.isfinite(t_hi) and t_hi > t_lo else None
    smap = SurfaceMap.from_result(result, particles=range(a, b + 1), t_window=t_window)
    step = max(1, smap.t.size // 200)           # ~200 frames: the mean is that of every frame to < 1 %
    try:
        w = solitary_wave_width(smap, threshold=WIDTH_THRESHOLD, particles=(lo, hi), step=step)
    except ValueError:                      # no frame with the pulse clear of the chain's ends
        return float("nan")
    return float(w.wavelength_particles)


def share_rescaled(source, target, factors):
    """Give `target` (`source` Hertz-rescaled, whole record) what was computed on `source`, rescaled exactly.

    The first passages (same samples; times x ``factors.t``, velocities x ``factors.v``), the pulse
    speed (/ ``factors.t``: positions are fixed, times scale) and the width
    (unchanged: the velocity field is the same up to one factor, and the threshold is relative) are
    v0-covariant, so a ``v0`` axis computes them once. Metrics that depend on an absolute level (the
    0.2 N of ``n_pulses``) still compute on `target`. Call it only when `target` covers the whole rescaled
    record (not trimmed).
    """
    d = _CACHE.get(source)
    if not d:
        return
    out = _CACHE.setdefault(target, {})
    if "first_passage" in d:
        fp = d["first_passage"]                                 # sample indices: the same; times, velocities scale
        out.setdefault("first_passage", type(fp)(fp.start, fp.stop, fp.index, fp.peak_s * factors.t,
                                                 fp.peak * factors.v, fp.half_max_s * factors.t))
    for key, value in d.items():                                # keyed by the horizon's sample count
        if isinstance(key, tuple) and key[0] == "speed":
            out.setdefault(key, value / factors.t)
        elif isinstance(key, tuple) and key[0] == "width":
            out.setdefault(key, value)


def force_train(result, point=None):
    """``{"n_pulses": k, "peak_forces_N": array}``: the solitary-wave train at the contact at 3/4 of the chain.

    The contact is the one between bead ``k = round(3 n / 4)`` and bead ``k + 1``. A pulse is a maximal
    interval in which its force exceeds 0.2 N (supplement IV); its peak force is the largest sample there,
    refined by a parabola (a diatomic chain's wave has two humps at one contact: one pulse). Pulses are
    counted while they start before ``t_k + 1.8 (x_wall - x_k) / V`` (``t_k``: bead k's first-passage peak
    time, ``V``: the leading-pulse speed), so the leading pulse's reflection from the wall, due back at
    about ``t_k + 2 (x_wall - x_k) / V``, is not counted.

    NaN (no peak forces), with the reason under :data:`NOTES_KEY`, when bead k is not passed inside the
    horizon (:func:`passed_beads`), the speed is unknown (no cut can be placed) or the counting window
    (or a pulse in it) runs past the horizon: a count cut short by the record is not reported.
    """
    chain = result.chain
    n = chain.n_beads
    k = min(max(int(round(0.75 * n)), 1), n - 1) if n > 1 else 0
    if k < 1:
        return {"n_pulses": 0, "peak_forces_N": np.zeros(0)}
    nan = {"n_pulses": float("nan"), "peak_forces_N": np.zeros(0)}
    m = passed_beads(result, point)
    k_h = _horizon_samples(result, point)
    if k > m:
        return dict(nan, **{NOTES_KEY: {"n_pulses": f"the leading pulse passed only beads 1-{m} within "
                                                    f"{_horizon_text(result, point)}; the count needs bead {k}"}})
    _, t_pk, _ = first_passage(result)
    V = pulse_speed(result, point)["speed_m_s"]
    if not np.isfinite(V):
        return dict(nan, **{NOTES_KEY: {"n_pulses": "no leading-pulse speed to place the wall reflection's return"}})
    x_wall = chain.positions[-1] + chain.radii[-1]
    t_cut = t_pk[k - 1] + 1.8 * (x_wall - chain.positions[k - 1]) / V
    if t_cut > result.t[k_h - 1]:
        return dict(nan, **{NOTES_KEY: {"n_pulses": f"the count runs to {t_cut:.4g} s, past "
                                                    f"{_horizon_text(result, point)}"}})
    F = _contact_force(result, k)[:k_h]
    above = np.concatenate([[False], F > FORCE_THRESHOLD_N, [False]])
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    peaks = []
    for a, b in zip(edges[::2], edges[1::2]):          # F[a:b] > threshold
        if result.t[a] >= t_cut:
            break
        if b >= k_h:
            return dict(nan, **{NOTES_KEY: {"n_pulses": f"a pulse at {result.t[a]:.4g} s runs past "
                                                        f"{_horizon_text(result, point)}"}})
        i = a + int(np.argmax(F[a:b]))
        peaks.append(parabolic_vertex(F[i - 1], F[i], F[i + 1])[1] if 0 < i < F.size - 1 else F[i])
    arr = np.asarray(peaks, dtype=float)
    return {"n_pulses": int(arr.size), "peak_forces_N": arr, BEADS_KEY: {"n_pulses": [k, k + 1]}}


#: Registry of named metrics: name -> function(result, point) -> dict.
METRICS = {
    "energy_error": energy_error,
    "E_lead": leading_energy,
    "speed_m_s": pulse_speed,
    "width_particles": wave_width,
    "n_pulses": force_train,
}

#: The metrics of a sweep when none are named (the columns of the issue's sweep.csv).
DEFAULT_METRICS = ("energy_error", "E_lead", "speed_m_s", "width_particles", "n_pulses")


def register_metric(name, func):
    """Register a metric under ``name`` (so ``metrics=[name]`` and the sweep settings can name it).

    Parameters
    ----------
    name : str
    func : callable
        ``func(result, point) -> dict``; module-level, so it pickles to worker processes.
    """
    if not callable(func):
        raise ValueError(f"metric {name!r} must be callable, got {func!r}")
    if name in METRICS and METRICS[name] is not func:
        raise ValueError(f"a metric named {name!r} is already registered")
    METRICS[str(name)] = func
    return func


def metric_name(m):
    """The name a metric is recorded under: its registry name, or ``module:qualname`` for a callable."""
    if isinstance(m, str):
        return m
    for k, f in METRICS.items():
        if f is m:
            return k
    return f"{getattr(m, '__module__', '?')}:{getattr(m, '__qualname__', repr(m))}"


def resolve_metrics(metrics):
    """Names and/or callables -> list of ``(name, callable)``; unknown names raise ``ValueError``."""
    if metrics is None:
        metrics = DEFAULT_METRICS
    if isinstance(metrics, str) or callable(metrics):
        metrics = [metrics]
    out = []
    for m in metrics:
        if isinstance(m, str):
            if m not in METRICS:
                raise ValueError(f"Unknown metric: {m!r}; use one of {', '.join(METRICS)} or a callable")
            out.append((m, METRICS[m]))
        elif callable(m):
            if "<locals>" in getattr(m, "__qualname__", "") or getattr(m, "__name__", "") == "<lambda>":
                raise ValueError(f"metric {metric_name(m)} is not a module-level function; it cannot be sent to "
                                 "worker processes (define it at module level)")
            out.append((metric_name(m), m))
        else:
            raise ValueError(f"metric {m!r} is neither a name nor a callable")
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ValueError(f"a metric is named twice in {names}")
    return out


def _hertz_peak_force(point, chain):
    """Peak force (N) of the striker's Hertz impact on bead 1 of `chain` at ``point.v0`` (an estimate of F_m)."""
    st = point.striker().resolved(chain)
    beta = float(sim.hertz_beta(chain.material, st.radius, chain.radii[0]))
    m1 = float(chain.masses[0])
    mstar = st.mass * m1 / (st.mass + m1)
    dm = (5.0 * mstar * point.v0 ** 2 / (4.0 * beta)) ** 0.4
    return beta * dm ** 1.5


#: Fraction of the chain length the leading pulse must cover inside the record, per metric (see record_needs).
_NEEDS = {"speed_m_s": 0.8, "width_particles": 0.75, "n_pulses": 0.75 + 1.8 * 0.25}


def record_needs(point, names):
    """Least record length (s) each of the metrics `names` needs at `point`, estimated before simulating.

    The leading pulse is taken at the speed of :func:`default_t_end`'s estimate (Nesterenko's speed in
    heavy beads at the striker's Hertz peak force: an upper bound, diatomic chains are slower), so a
    record shorter than this is certainly too short: ``speed_m_s`` needs the pulse past 80 % of the chain,
    ``width_particles`` past 3/4, ``n_pulses`` its counting window (3/4 of the chain, then 1.8 times the
    rest), ``E_lead`` past its furthest particle P (+ 2 beads).

    Parameters
    ----------
    point : Point
    names : iterable of str
        Metric names; names without a known need are left out.

    Returns
    -------
    dict of {str: float}
    """
    crossing = default_t_end(point, margin=1.0)          # L / V_est
    n = int(point.n_beads)
    out = {}
    for name in names:
        if name in _NEEDS:
            out[name] = _NEEDS[name] * crossing + (2.0 / n) * crossing * (name != "n_pulses")
        elif name == "E_lead" and point.energy_at:
            out[name] = min(1.0, (max(point.energy_at) + 2) / n) * crossing
    return out


def default_t_end(point, margin=1.6, *, chain=None):
    """Record length (s) for the leading pulse to cross the chain: ``margin * L / V_est``.

    ``L`` is the chain length, ``V_est`` Nesterenko's solitary-wave speed
    (:func:`ldvkit.analysis.nesterenko_speed`) in a homogeneous chain of heavy beads at the peak force of
    the striker's Hertz impact on bead 1. The margin covers diatomic chains, which are slower, and the
    metrics' need to see the pulse at 80 % of the chain and the force train at 3/4 until the wall
    reflection returns. It scales as ``v0^(-1/5)``, like the Hertz rescaling.

    Parameters
    ----------
    point : Point
    margin : float
    chain : sim.Chain, optional
        ``point.chain()``, when the caller has built it already (it is built once per point).

    Returns
    -------
    float, s
    """
    chain = point.chain() if chain is None else chain
    L = float(2.0 * np.sum(chain.radii))
    V = nesterenko_speed(_hertz_peak_force(point, chain), 1e-3 * point.heavy_diameter_mm, chain.material)
    return margin * L / V


# --------------------------------------------------------------------------------- the paper's metrics
# (``ldvkit paper`` runs its mass-ratio and striker scans through the sweep engine with these)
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
    v = np.asarray(result.v, dtype=float)
    idx = leading_peak(v, fraction=0.3)                      # (n_t,), 0-based
    E = result.particle_energy() / result.E0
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
        The leading pulse's peak force is measured over contacts ``contact .. contact + speed_span``, its
        speed over beads ``contact .. contact + speed_span`` (the sweep's ``speed_m_s`` rule there:
        half-maximum arrivals, :func:`_fit_speed`).

    Returns
    -------
    dict
        ``peak_forces_N`` (ndarray, largest first in time order), ``n_pulses``, ``t_cut_s`` (the
        wall reflection's estimated return), ``lead_force_N`` (mean peak force of the leading pulse
        over the speed span), ``lead_speed_m_s`` (the report's speed rule, README "Which pulse speed").

    Notes
    -----
    Column ``c`` of ``result.forces()`` is the contact between beads c and c + 1 (column 0 is the
    striker's).  The reflection is taken to return at ``t_wall + (t_wall - t_c)``, with
    ``t_c``, ``t_wall`` the times the force first exceeds the threshold at the measuring contact
    and at the wall (the leading pulse runs back at about its own speed); peaks after that are
    not counted.
    """
    from scipy.signal import find_peaks  # lazy: scipy.signal (~0.5 s) for the paper's striker scan only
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
    fp = []
    for c in range(contact, hi + 1):
        fcc = F[c]
        j = np.flatnonzero(fcc > 0.5 * np.max(fcc[keep]) if keep.any() else fcc > threshold_N)
        if j.size == 0:
            continue
        j1 = j[0]
        while j1 + 1 < fcc.size and fcc[j1 + 1] >= fcc[j1]:
            j1 += 1
        fp.append(fcc[j1])
    V = _fit_speed(result, contact, hi)              # beads contact..hi: the one speed rule (half-maximum arrivals)
    return {"peak_forces_N": np.asarray(peaks, dtype=float), "n_pulses": int(peaks.size), "t_cut_s": float(t_cut),
            "lead_force_N": float(np.mean(fp)) if fp else float("nan"), "lead_speed_m_s": V}




def scan_metric(result, point=None):
    """Sweep metric of the mass-ratio scan: :func:`lead_ratio_metric` with P1 = 40, P2 = 120, 11 particles."""
    return lead_ratio_metric(result, point, particles=(40, 120), window=11)


def striker_train_metric(result, point=None):
    """Sweep metric of the striker scan: :func:`train_metric` at contact ``n_beads // 3`` (300 beads: 100-101)."""
    n = result.chain.n_beads
    c = n // 3
    return train_metric(result, point, contact=c, speed_span=min(100, n - c - 20))
