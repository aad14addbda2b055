"""Pulse tracking along the chain: arrival times, peak velocity and force, speed, width.

The leading pulse is followed with the front-most-peak tracker shared with the energy
analysis (:func:`ldvkit.analysis._tracking.leading_peak`); speeds come from linear fits of
arrival time against the particles' positions (``SurfaceMap.positions_m``). Nesterenko's
solitary-wave speed gives the reference curve of the speed-force relation ``V ~ F_m^{1/6}``.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy  # lazy: scipy.stats (~0.3 s) loads on first use (scipy's lazy submodules), only for speed fits

import sim

from .._stats import nan_stats
from .._blocks import block_length, map_view
from ._errors import AnalysisError
from ._result import KeyAccess
from ._result import finite_range as _finite_range
from ._result import count as _count
from ._result import int_range as _int_range
from ._result import pm as _pm
from ._result import shape as _shape
from ._passage import ARRIVAL, arrival_speed, check_arrival, first_passage
from ._tracking import leading_peak, noise_sigma
from .energy import contact_forces

__all__ = ["PulseTrack", "track_pulse", "PulseSpeed", "pulse_speed", "SpeedForceFit", "fit_speed_force",
           "speed_force_relation",
           "nesterenko_speed", "WidthResult", "solitary_wave_width"]


def _consecutive(m, what):
    if m.n_p > 1 and np.any(np.diff(m.particles) != 1):
        gap = int(np.flatnonzero(np.diff(m.particles) != 1)[0])
        raise AnalysisError(f"{what} needs consecutive particles; the map jumps from particle "
                            f"{m.particles[gap]} to {m.particles[gap + 1]} (select a range first)")
    if m.n_p < 3:
        raise AnalysisError(f"{what} needs at least 3 particles; the map has {m.n_p}")


def _floor(m, noise_sigmas):
    sig = noise_sigma(m)
    return (noise_sigmas * sig) if np.any(sig > 0) else None


# ------------------------------------------------------------------------------------ tracking
@dataclass
class PulseTrack(KeyAccess):
    """The leading pulse at every particle (result of :func:`track_pulse`).

    Attributes
    ----------
    particles : ndarray of int, shape (n_p,)
    positions_m : ndarray, shape (n_p,), m
    arrival_s : ndarray, shape (n_rep, n_p), s
        Arrival of the leading pulse (half-maximum rise or peak time, see :func:`track_pulse`).
    peak_velocity_m_s : ndarray, shape (n_rep, n_p), m/s
    peak_force_N : ndarray, shape (n_rep, n_p), N
        Peak compressive force on the particle's two contacts while the pulse passes (the larger
        of the two; from :func:`ldvkit.analysis.energy.contact_forces`). In a diatomic chain the
        heavy-light and light-heavy contacts peak differently; taking the larger one at every
        particle gives the pulse amplitude ``F_m`` without the alternation.
    """

    particles: np.ndarray
    positions_m: np.ndarray
    arrival_s: np.ndarray
    peak_velocity_m_s: np.ndarray
    peak_force_N: np.ndarray

    def mean_arrival_s(self):
        """(n_p,) arrival time averaged over repetitions (NaN where none), s."""
        return _nanmean(self.arrival_s)

    def __repr__(self):
        return (f"PulseTrack({_count(np.shape(self.arrival_s)[0], 'repetition')} x {np.size(self.particles)} particles "
                f"{_int_range(self.particles)}, mean arrival {_finite_range(self.mean_arrival_s(), 1e3, '.3g', 'ms')}, "
                f"peak force {_finite_range(self.peak_force_N, 1.0, '.3g', 'N')})")

    def plot(self, ax=None, **kw):
        """Arrival time of the leading pulse against particle, each repetition and their mean; returns the Axes.

        ``ax`` default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`); ``kw`` go to ``ax.plot`` of
        the mean.
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        ax = plot.notebook_axes(ax)
        a = np.atleast_2d(np.asarray(self.arrival_s, dtype=float))
        for r in range(a.shape[0]):
            ax.plot(self.particles, a[r] * 1e3, ".", ms=3, color="0.6", label="repetitions" if r == 0 else None)
        kw.setdefault("color", plot.MEASURED)
        kw.setdefault("label", "mean over repetitions")
        ax.plot(self.particles, self.mean_arrival_s() * 1e3, "-", **kw)
        ax.set_xlabel("particle number")
        ax.set_ylabel("arrival of the leading pulse (ms)")
        ax.legend(loc="best")
        return ax


def _nanmean(a, axis=0):
    """Mean over `axis` of the finite values (:func:`ldvkit._stats.nan_stats`)."""
    return nan_stats(a, axis=axis)[0]


def track_pulse(surface_map, *, arrival=ARRIVAL, fraction=0.3, noise_sigmas=5.0, reach=2):
    """Arrival time, peak velocity and peak contact force of the leading pulse at every particle.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
        Consecutive particles.
    arrival : {"half_max", "peak"}
        Arrival time definition (:func:`ldvkit.analysis.first_passage`): ``"half_max"``
        (default, :data:`ldvkit.analysis.ARRIVAL`: the rule of every speed ldvkit reports), when the
        velocity first rises through half of its peak (linear interpolation between samples) -- robust
        where the peak is flat or double-humped, as for the light beads of AR2; ``"peak"``, the time of
        the velocity maximum (parabolic sub-sample refinement).
    fraction, noise_sigmas : float
        Leading-peak thresholds, as in :func:`ldvkit.analysis.leading_pulse_energy`.
    reach : int
        A particle's peak is searched while the tracked leading peak is within ``reach``
        particles of it (2 covers a diatomic chain, where the front-most peak sits on the
        light beads).

    Returns
    -------
    PulseTrack

    Notes
    -----
    A particle's leading pulse is searched while the tracked front-most peak is within
    ``reach`` particles of it; its peak velocity is the maximum there, refined by a parabola
    through the three samples around it (:func:`ldvkit.analysis.first_passage`, on each repetition).

    Memory: the tracker works on blocks of time samples and the contact forces on blocks of particles of
    one repetition (:data:`~ldvkit._blocks.BLOCK_VALUES` values each), so beyond the map the
    temporaries are a few tens of MB whatever its size.

    Examples
    --------
    A pulse moving at 500 m/s over particles 17.5 mm apart:

    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> x = np.arange(30) * 0.0175; t = np.arange(2000) * 1e-6
    >>> v = np.exp(-((t[None, :] - x[:, None] / 500.0 - 1e-4) / 2e-5) ** 2)
    >>> m = SurfaceMap(t, np.arange(1, 31), v, x, np.ones(30), np.ones(30, bool), 1.0, 1.0)
    >>> tr = track_pulse(m)
    >>> tp = track_pulse(m, arrival="peak")
    >>> round(float(tp.arrival_s[0, 10] * 1e6), 3)   # 100 us + 0.175 m / 500 m/s
    450.0
    >>> round(float((tr.arrival_s[0, 10] - tp.arrival_s[0, 10]) * 1e6), 1)   # half max: 2e-5 * sqrt(ln 2) s earlier
    -16.7
    """
    m = surface_map
    _consecutive(m, "track_pulse")
    if isinstance(reach, bool) or not isinstance(reach, (int, np.integer)) or reach < 0:
        raise ValueError(f"reach={reach!r}; need an integer >= 0")
    check_arrival(arrival)
    v = np.asarray(m.v, dtype=float)
    n_rep, n_p, n_t = v.shape
    idx = leading_peak(v, fraction=fraction, floor=_floor(m, noise_sigmas))
    arr = np.full((n_rep, n_p), np.nan)
    pv = np.full((n_rep, n_p), np.nan)
    pf = np.full((n_rep, n_p), np.nan)
    per = block_length(n_t)
    for r in range(n_rep):
        fp = first_passage(v[r], m.t, dt=m.dt, reach=reach, lead=idx[r])
        arr[r] = fp.arrival_s(arrival)
        pv[r] = fp.peak
        for j0 in range(0, n_p, per):
            # contact forces one block of particles of one repetition at a time (with the neighbour on each
            # side their contacts need): the temporaries scale with the block, not the map
            j1 = min(j0 + per, n_p)
            h0 = max(j0 - 1, 0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                FL, FR = contact_forces(map_view(m, r, h0, min(j1 + 1, n_p)))
            for j in range(j0, j1):
                if fp.index[j] < 0:
                    continue
                a, b = int(fp.start[j]), int(fp.stop[j])
                fseg = np.concatenate([FL[0, j - h0, a:b], FR[0, j - h0, a:b]])
                if np.any(np.isfinite(fseg)):
                    pf[r, j] = np.nanmax(fseg)
    return PulseTrack(m.particles.copy(), m.positions_m.copy(), arr, pv, pf)


# --------------------------------------------------------------------------------------- speed
@dataclass
class PulseSpeed(KeyAccess):
    """Pulse speed along the chain (result of :func:`pulse_speed`).

    Attributes
    ----------
    pulse_speed_m_s : float, m/s
        Slope of a straight-line fit of position against mean arrival time over the particles used.
    stderr_m_s : float, m/s
        Standard error of that speed (from the fit).
    pulse_speed_profile : dict
        ``{"particle": ndarray of int, "speed_m_s": ndarray}``: local speed per particle from a
        centred sliding fit over ``span`` particles (NaN at the ends).
    particles_used : ndarray of int
    track : PulseTrack
    """

    pulse_speed_m_s: float
    stderr_m_s: float
    pulse_speed_profile: dict
    particles_used: np.ndarray
    track: PulseTrack

    def __repr__(self):
        prof = self.pulse_speed_profile or {}
        return (f"PulseSpeed({_pm(self.pulse_speed_m_s, self.stderr_m_s, '.4g', 'm/s')} over particles "
                f"{_int_range(self.particles_used)} ({np.size(self.particles_used)}), local speed "
                f"{_finite_range(prof.get('speed_m_s', []), 1.0, '.4g', 'm/s')}, "
                f"{_count(np.shape(self.track.arrival_s)[0], 'repetition')})")

    def plot(self, ax=None, *, sim=None, **kw):
        """Local speed against particle with the fitted speed (:func:`ldvkit.plot.pulse_speed_profile`).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`).
        sim : PulseSpeed, optional
            The simulation's speed, drawn as a line (profile) and a dotted fitted speed.
        **kw
            Passed to :func:`ldvkit.plot.pulse_speed_profile`.

        Returns
        -------
        Axes
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        prof = self.pulse_speed_profile
        if sim is not None:
            kw.setdefault("sim_particle", sim.pulse_speed_profile["particle"])
            kw.setdefault("sim_speed_m_s", sim.pulse_speed_profile["speed_m_s"])
            kw.setdefault("sim_fitted", sim.pulse_speed_m_s)
        kw.setdefault("fitted", self.pulse_speed_m_s)
        return plot.pulse_speed_profile(prof["particle"], prof["speed_m_s"], ax=plot.notebook_axes(ax), **kw)


def pulse_speed(surface_map_or_track, *, particles=None, span=3, **track_options):
    """Speed of the leading pulse, fitted along the chain, and its local profile.

    Parameters
    ----------
    surface_map_or_track : ldvkit.SurfaceMap or PulseTrack
        A map is tracked first with :func:`track_pulse` (``track_options`` passed on).
    particles : (int, int), optional
        First and last particle number of the overall fit (default: every tracked particle).
    span : int
        Odd number of particles of each local fit of the profile (>= 3). The default 3 is the
        centred difference ``(x_{n+1} - x_{n-1}) / (t_{n+1} - t_{n-1})``, which is free of the
        heavy/light alternation of arrival times in a diatomic chain; wider spans smooth noise.

    Returns
    -------
    PulseSpeed
        Also readable as ``result["pulse_speed_m_s"]``, ``result["pulse_speed_profile"]``.

    Notes
    -----
    Fit of mean arrival time against position, ``t = x / V + t0`` (least squares in time,
    :func:`ldvkit.analysis.arrival_speed`, the one speed fit), so ``V`` is in m/s. The arrival rule is
    ``track_options["arrival"]``, default ``"half_max"`` (README, "Which pulse speed").

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> x = np.arange(30) * 0.0175; t = np.arange(2000) * 1e-6
    >>> v = np.exp(-((t[None, :] - x[:, None] / 500.0 - 1e-4) / 2e-5) ** 2)
    >>> m = SurfaceMap(t, np.arange(1, 31), v, x, np.ones(30), np.ones(30, bool), 1.0, 1.0)
    >>> round(float(pulse_speed(m).pulse_speed_m_s), 2)
    500.0
    """
    tr = surface_map_or_track if isinstance(surface_map_or_track, PulseTrack) else \
        track_pulse(surface_map_or_track, **track_options)
    if isinstance(span, bool) or not isinstance(span, (int, np.integer)) or span < 3 or span % 2 == 0:
        raise ValueError(f"span={span!r}; need an odd number of particles >= 3")
    ta = tr.mean_arrival_s()
    x = tr.positions_m
    use = np.ones(x.size, dtype=bool)
    if particles is not None:
        use = (tr.particles >= particles[0]) & (tr.particles <= particles[1])
        if not use.any():
            raise AnalysisError(f"particles={particles!r} selects none of the tracked particles "
                                f"{tr.particles[0]}..{tr.particles[-1]}")
    V, se = arrival_speed(x[use], ta[use])
    if not np.isfinite(V):
        raise AnalysisError("the leading pulse was found at fewer than 3 particles (or did not move forward); "
                            "no speed can be fitted")
    h = span // 2
    prof = np.full(x.size, np.nan)
    for j in range(h, x.size - h):
        prof[j] = arrival_speed(x[j - h:j + h + 1], ta[j - h:j + h + 1])[0]
    return PulseSpeed(float(V), float(se), {"particle": tr.particles.copy(), "speed_m_s": prof},
                      tr.particles[use & np.isfinite(ta)], tr)


@dataclass
class SpeedForceFit(KeyAccess):
    """Power-law fit ``V = prefactor * F_m**exponent`` (result of :func:`fit_speed_force`).

    Attributes
    ----------
    exponent : float
        Fitted exponent (1/6 for solitary waves in a Hertzian chain).
    prefactor : float, m/s per N^exponent
    stderr : float
        Standard error of the exponent.
    F_m, V : ndarray or None, N and m/s
        The points fitted (finite, positive pairs).
    """

    exponent: float
    prefactor: float
    stderr: float
    F_m: np.ndarray | None = None
    V: np.ndarray | None = None

    def __call__(self, F_m):
        """The fitted speed at peak force ``F_m`` (N), m/s."""
        return self.prefactor * np.asarray(F_m, dtype=float) ** self.exponent

    def __repr__(self):
        n = 0 if self.F_m is None else int(np.size(self.F_m))
        return (f"SpeedForceFit(V = {self.prefactor:.4g} m/s * (F_m/N)^({_pm(self.exponent, self.stderr, '.4g')}), "
                f"{n} points" + (f", F_m {_finite_range(self.F_m, 1.0, '.3g', 'N')})" if n else ")"))

    def plot(self, ax=None, *, nesterenko=None, **kw):
        """The points and the fitted power law on log-log axes (:func:`ldvkit.plot.speed_force`).

        ``ax`` default: a new pyplot figure; ``nesterenko``: optional ``f(F_m) -> V`` drawn dotted (e.g.
        ``lambda F: nesterenko_speed(F, d)``). Returns the Axes.
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        return plot.speed_force(self.F_m if self.F_m is not None else [], self.V if self.V is not None else [],
                                ax=plot.notebook_axes(ax), exponent=self.exponent, prefactor=self.prefactor,
                                nesterenko=nesterenko, **kw)


def fit_speed_force(F_m, V):
    """Fit the speed-force relation ``V ~ F_m^p`` on log-log axes.

    Parameters
    ----------
    F_m : array_like, N
        Peak contact forces (> 0).
    V : array_like, m/s
        Speeds (> 0), one per force (e.g. per impact velocity, or per pulse of a train).

    Returns
    -------
    SpeedForceFit

    Raises
    ------
    ValueError
        Fewer than 2 finite positive pairs, or a single force value.

    Examples
    --------
    >>> F = np.array([10.0, 50.0, 200.0])
    >>> round(fit_speed_force(F, 120.0 * F ** (1 / 6)).exponent, 6)
    0.166667
    """
    F_m = np.asarray(F_m, dtype=float).ravel()
    V = np.asarray(V, dtype=float).ravel()
    if F_m.shape != V.shape:
        raise ValueError(f"F_m has {F_m.size} values and V {V.size}; need one speed per force")
    ok = np.isfinite(F_m) & np.isfinite(V) & (F_m > 0) & (V > 0)
    if ok.sum() < 2 or np.ptp(np.log(F_m[ok])) == 0:
        raise AnalysisError(f"need at least 2 distinct positive forces with positive speeds; got {int(ok.sum())}")
    res = scipy.stats.linregress(np.log(F_m[ok]), np.log(V[ok]))
    se = float(res.stderr) if ok.sum() > 2 else float("nan")
    return SpeedForceFit(float(res.slope), float(math.exp(res.intercept)), se, F_m[ok], V[ok])


def speed_force_relation(surface_map_or_speed, *, particles=None, **speed_options):
    """Local pulse speed against peak force along the chain, fitted as ``V ~ F_m^p``.

    Parameters
    ----------
    surface_map_or_speed : ldvkit.SurfaceMap or PulseSpeed
        A map is run through :func:`pulse_speed` first (``speed_options`` passed on).
    particles : (int, int), optional
        First and last particle of the fit (default: every particle with a local speed).

    Returns
    -------
    SpeedForceFit
        Mean over repetitions of each particle's peak force (``PulseTrack.peak_force_N``) against
        the local speed profile. A decaying pulse that stays solitary (R2's leading pulse, for
        instance) gives ``p`` close to 1/6; compare with :func:`nesterenko_speed` for a
        homogeneous chain.

    Examples
    --------
    See ``tests/analysis/test_analysis_physics.py`` (R2: p = 0.1667 over particles 31-280).
    """
    sp = surface_map_or_speed if isinstance(surface_map_or_speed, PulseSpeed) else \
        pulse_speed(surface_map_or_speed, **speed_options)
    F = _nanmean(sp.track.peak_force_N)
    V = np.asarray(sp.pulse_speed_profile["speed_m_s"], dtype=float)
    use = np.ones(F.size, dtype=bool)
    if particles is not None:
        use = (sp.track.particles >= particles[0]) & (sp.track.particles <= particles[1])
    return fit_speed_force(F[use], V[use])


def nesterenko_speed(F_m, diameter, material=None):
    """Nesterenko's solitary-wave speed in an uncompressed homogeneous Hertzian chain.

    ``V_s = 0.6802 (2E / (a rho^{3/2} (1 - nu^2)))^{1/3} F_m^{1/6}``

    Parameters
    ----------
    F_m : float or array_like, N
        Peak contact force of the wave.
    diameter : float, m
        Bead diameter ``a``.
    material : object with ``E`` (Pa), ``nu``, ``rho`` (kg/m^3), optional
        Default chrome steel (``sim.CHROME_STEEL``: 210 GPa, 0.29, 7810 kg/m^3).

    Returns
    -------
    V_s : float or ndarray, m/s

    References
    ----------
    V. F. Nesterenko, *Dynamics of Heterogeneous Materials* (Springer, 2001), ch. 1.

    Examples
    --------
    >>> round(float(nesterenko_speed(100.0, 19.05e-3)), 1)   # chrome steel, 19.05 mm beads
    478.8
    """
    if material is None:
        material = sim.CHROME_STEEL
    a = float(diameter)
    if not (a > 0 and math.isfinite(a)):
        raise ValueError(f"diameter={diameter!r} m; need a finite value > 0")
    E, nu, rho = float(material.E), float(material.nu), float(material.rho)
    F = np.asarray(F_m, dtype=float)
    if np.any(F < 0):
        raise ValueError("F_m must be >= 0 N (compressive peak force)")
    out = 0.6802 * (2.0 * E / (a * rho ** 1.5 * (1.0 - nu * nu))) ** (1.0 / 3.0) * F ** (1.0 / 6.0)
    return float(out) if out.ndim == 0 else out


# --------------------------------------------------------------------------------------- width
@dataclass
class WidthResult(KeyAccess):
    """Solitary-wave width by the n + 1 rule (result of :func:`solitary_wave_width`).

    Attributes
    ----------
    wavelength_particles : float
        Mean of ``widths`` over the frames counted (particles); also ``float(result)``.
    std : float
        Standard deviation (ddof=1) over those frames.
    n_frames : int
    widths : ndarray, shape (n_rep, n_t)
        ``n + 1`` per repetition and time; NaN where the frame was not counted.
    counts : ndarray, shape (n_rep, n_t)
        ``n``, the particles above threshold in the block around the peak.
    threshold_m_s : ndarray, shape (n_rep, n_t), m/s
        The velocity threshold used in each frame.
    """

    wavelength_particles: float
    std: float
    n_frames: int
    widths: np.ndarray
    counts: np.ndarray
    threshold_m_s: np.ndarray

    def __float__(self):
        return float(self.wavelength_particles)

    def __repr__(self):
        return (f"WidthResult({_pm(self.wavelength_particles, self.std, '.3g', 'particles')} (n + 1 rule, mean ± s.d.) "
                f"over {int(self.n_frames)} frames of {_shape(self.widths)} (repetitions x times))")

    def plot(self, ax=None, **kw):
        """Histogram of the widths over the frames counted, with the mean ± s.d.
        (:func:`ldvkit.plot.width_histogram`); ``ax`` default: a new pyplot figure. Returns the Axes."""
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        return plot.width_histogram(self.widths, ax=plot.notebook_axes(ax), mean=self.wavelength_particles,
                                    std=self.std, **kw)


def solitary_wave_width(surface_map, *, threshold=1e-3, noise_sigmas=3.0, fraction=0.3, t_window=None,
                        particles=None, step=1):
    """Width of the leading solitary wave: particles above a threshold around the peak, plus one.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
        Consecutive particles.
    threshold : float
        Fraction of the peak velocity (default 0.1 %, supplement V).
    noise_sigmas : float
        On measured maps the threshold is raised to this many noise sigmas of the pre-impact
        baseline (the largest sigma of the repetition's traces) where that is higher.
    fraction : float
        Leading-peak tracker threshold (see :func:`ldvkit.analysis.leading_pulse_energy`).
    t_window : (float, float), optional, s
        Frames counted.
    particles : (int, int), optional
        Count only frames whose peak lies on these particles (e.g. skip the formation region).
    step : int
        Count every ``step``-th time sample as a frame.

    Returns
    -------
    WidthResult

    Raises
    ------
    ValueError
        Threshold outside (0, 1), no frame to count.

    Notes
    -----
    In each frame (one time sample of one repetition) the peak is the largest velocity within
    two particles of the tracked leading peak. The block is the contiguous run of particles
    around it whose velocity exceeds ``max(threshold * v_peak, noise_sigmas * sigma)``; a
    trailing pulse separated by a particle below threshold is not counted. Frames whose block
    touches the first or last particle of the map, or a missing trace, are skipped (the block
    may extend beyond it). On measured maps the noise floor (3 sigmas by default, the
    tracker's own 5 sigmas for finding the peak) shortens the block compared with a noise-free
    simulation at 0.1 %: compare widths at equal thresholds. The width is ``n + 1``
    (supplement V: the +1 accounts for the smoothly decaying edges).

    Memory: the tracker and the frames work on blocks of time samples
    (:data:`~ldvkit._blocks.BLOCK_VALUES` values), so beyond the map itself the temporaries are a
    few MB and the outputs ``(n_rep, n_t)`` arrays; a map not in float64 is converted once.

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> n = np.arange(40); t = np.arange(3) * 1e-6
    >>> v = np.clip(1 - np.abs(n - 20) / 3.5, 0, None)[:, None] * np.ones(3)   # 7 particles > 0
    >>> m = SurfaceMap(t, n + 1, v, n * 0.019, np.ones(40), np.ones(40, bool), 1.0, 1.0)
    >>> float(solitary_wave_width(m))
    8.0
    """
    m = surface_map
    _consecutive(m, "solitary_wave_width")
    if not (0.0 < threshold < 1.0):
        raise ValueError(f"threshold={threshold!r}; need a fraction of the peak velocity in (0, 1), e.g. 1e-3")
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"step={step!r}; need an integer >= 1")
    v = np.asarray(m.v, dtype=float)
    n_rep, n_p, n_t = v.shape
    sig = noise_sigma(m)
    noisy = bool(np.any(sig > 0))
    floor = (noise_sigmas * sig) if noisy else None
    idx = leading_peak(v, fraction=fraction, floor=(5.0 * sig) if noisy else None)
    frame = np.zeros(n_t, dtype=bool)
    frame[::step] = True
    if t_window is not None:
        frame &= (m.t >= t_window[0]) & (m.t <= t_window[1])
    counts = np.full((n_rep, n_t), np.nan)
    thr_all = np.full((n_rep, n_t), np.nan)
    per = block_length(n_p)
    for r in range(n_rep):
        fin = np.isfinite(floor[r]) if floor is not None else None
        s_r = float(np.max(floor[r][fin])) if floor is not None and fin.any() else 0.0   # missing traces: NaN
        todo = np.flatnonzero(frame & (idx[r] >= 0))
        w, i0 = None, -1
        for i in todo:
            if w is None or i >= i0 + per:
                # the frames of one block of time samples, missing samples as -inf (n_p x per values)
                i0 = int(i)
                w = np.where(np.isnan(v[r, :, i0:i0 + per]), -np.inf, v[r, :, i0:i0 + per])
            c0 = idx[r, i]
            lo, hi = max(c0 - 2, 0), min(c0 + 3, n_p)
            c = lo + int(np.argmax(w[lo:hi, i - i0]))
            if particles is not None and not (particles[0] <= m.particles[c] <= particles[1]):
                continue
            vp = w[c, i - i0]
            if not np.isfinite(vp) or vp <= 0:
                continue
            thr = max(threshold * vp, s_r)
            if vp <= thr:
                continue                      # the peak itself is within the noise
            above = w[:, i - i0] > thr
            a = c
            while a > 0 and above[a - 1]:
                a -= 1
            b = c
            while b < n_p - 1 and above[b + 1]:
                b += 1
            if a == 0 or b == n_p - 1 or np.isnan(v[r, a - 1, i]) or np.isnan(v[r, b + 1, i]):
                continue                      # the block may extend past the map or a missing trace
            counts[r, i] = b - a + 1
            thr_all[r, i] = thr
    widths = counts + 1
    good = np.isfinite(widths)
    if not good.any():
        raise AnalysisError("no frame to count: the leading pulse was never found clear of the map's ends "
                            "(map too short, or t_window/particles exclude every frame)")
    vals = widths[good]
    std = float(np.std(vals, ddof=1)) if vals.size > 1 else float("nan")
    return WidthResult(float(vals.mean()), std, int(vals.size), widths, counts, thr_all)
