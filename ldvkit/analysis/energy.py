"""Per-particle energy from measured velocities, and the energy carried by the leading pulse.

Displacements come from integrating the velocity from rest at the impact (cumulative
trapezoid); contact potentials from the chain's Hertz coefficients. See :func:`particle_energy`
(paper supplement I, DESIGN.md) and :func:`leading_pulse_energy` (paper Fig. 4).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy  # lazy: scipy.integrate/.signal (~1 s) load on first use (scipy's lazy submodules), only for energies

from .._deprecation import deprecated_attribute, warn_deprecated
from .._stats import nan_stats
from ._errors import AnalysisError
from ._result import KeyAccess
from ._result import finite_range as _finite_range
from ._result import count as _count
from ._result import int_range as _int_range
from ._result import pm as _pm
from .._blocks import block_length, map_view
from ._tracking import leading_peak, noise_sigma

__all__ = ["displacement", "contact_forces", "particle_energy", "leading_pulse_energy", "EnergyCurve",
           "EnergyPoint", "quote_energy", "pulse_energy_particles", "pulse_energy_at", "N_PARTICLES",
           "N_PARTICLES_R1"]

#: Particles summed for the leading-pulse energy (paper supplement) ...
N_PARTICLES = 7
#: ... and for a first-resonance chain (mass ratio ~0.59, R1), whose beating packet is wider.
N_PARTICLES_R1 = 9
#: Mass ratios (light / heavy) taken as the first resonance for :func:`pulse_energy_particles`.
R1_MASS_RATIOS = (0.5, 0.7)


def displacement(surface_map):
    """Displacement of every particle, integrated from rest at the impact.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap

    Returns
    -------
    u : ndarray, shape (n_rep, n_p, n_t), m
        ``u = 0`` up to the last grid time ``t <= 0`` (the chain is at rest before the impact;
        pre-impact noise is not integrated), then the cumulative trapezoid of ``v``.
        A map starting after t = 0 is taken at rest at its first sample.

    Notes
    -----
    The trapezoid rule's error is ``-dt^2/12 * (v'(t) - v'(0))`` per particle (second order);
    at the simulator's 1 MHz sampling it stays below ~1e-4 of the peak compression of a
    paper chain (``tests/analysis/test_analysis_energy.py`` prints the measured value).
    """
    t = surface_map.t
    i0 = int(np.searchsorted(t, 0.0, side="right")) - 1 if t[0] <= 0 else 0
    i0 = max(i0, 0)
    v = np.asarray(surface_map.v, dtype=float)
    u = np.zeros(v.shape)
    if t.size - i0 >= 2:
        u[..., i0:] = scipy.integrate.cumulative_trapezoid(v[..., i0:], t[i0:], axis=-1, initial=0.0)
    return u


def _striker_beta(surface_map):
    """Hertz coefficient of the striker-bead 1 contact, N/m^1.5, or None: the one the map carries
    (:attr:`ldvkit.SurfaceMap.striker_beta`, set from the simulation or the experiment)."""
    beta = getattr(surface_map, "striker_beta", None)
    return float(beta) if beta is not None and np.isfinite(beta) else None


def _edge_betas(surface_map):
    """beta of the contact on the left and on the right of every map particle (NaN where unknown)."""
    p = surface_map.particles
    n_p = p.size
    left = np.full(n_p, np.nan)
    right = np.full(n_p, np.nan)
    ch = surface_map.chain
    if ch is not None and hasattr(ch, "bead_beta"):
        bb = np.asarray(ch.bead_beta, dtype=float)
        for j, n in enumerate(p):
            if n >= 2:
                left[j] = bb[n - 2]
            elif n == 1:
                b = _striker_beta(surface_map)
                left[j] = np.nan if b is None else b
            if n <= bb.size:
                right[j] = bb[n - 1]
            elif n == ch.n_beads and getattr(ch, "wall_right", False):
                right[j] = ch.wall_right_beta
    elif surface_map.bead_beta is not None and surface_map.bead_beta.size == n_p - 1:
        right[:-1] = surface_map.bead_beta
        left[1:] = surface_map.bead_beta
    return left, right


def contact_forces(surface_map, u=None, *, accel_window=9):
    """Contact force on the left and right of every particle, from displacements and Newton's law.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
    u : ndarray, shape (n_rep, n_p, n_t), m, optional
        Displacements (default :func:`displacement`).
    accel_window : int
        Odd number of samples of the Savitzky-Golay (cubic) derivative giving the acceleration
        for Newton's law (default 9: 9 us at 1 MHz, well inside a ~100 us contact); 3 is a
        plain central difference.

    Returns
    -------
    F_left, F_right : ndarray, shape (n_rep, n_p, n_t), N
        Compressive force of the contact before and after each particle (NaN where unknown).

    Notes
    -----
    Between consecutive map particles ``F = beta [u_n - u_{n+1}]_+^{3/2}`` (DESIGN.md). The last
    bead before a rigid wall: ``F = beta_wall [u_N]_+^{3/2}``. A contact whose partner is not
    measured (the striker on bead 1, a particle outside the map or missing in a repetition)
    follows from Newton's law on the measured particle, ``F_left = M a + F_right`` or
    ``F_right = F_left - M a`` (``a`` from a cubic Savitzky-Golay derivative over
    ``accel_window`` samples, :func:`scipy.signal.savgol_filter`, taken as zero before the
    impact), clipped at zero (no tension); it stays NaN when neither side is known. On measured
    data this differentiates noise: on the synthetic AR1 sample data (0.3 % LDV noise, 1 MHz)
    bead 1's energy is off the noise-free value by 0.16 % of E0 rms with the default window
    (0.35 % with a central difference); on a noise-free simulation the window changes nothing
    visible (1.6e-4 of E0 against ``Result.particle_energy()``).
    """
    m = surface_map
    if u is None:
        u = displacement(m)
    v = np.asarray(m.v, dtype=float)
    n_rep, n_p, n_t = v.shape
    bl, br = _edge_betas(m)
    FL = np.full(v.shape, np.nan)
    FR = np.full(v.shape, np.nan)
    consec = np.diff(m.particles) == 1
    for j in range(n_p - 1):
        if consec[j] and np.isfinite(br[j]):
            d = np.maximum(u[:, j] - u[:, j + 1], 0.0)
            f = br[j] * d * np.sqrt(d)
            FR[:, j] = f
            FL[:, j + 1] = f
    ch = m.chain
    if ch is not None and getattr(ch, "wall_right", False) and m.particles[-1] == getattr(ch, "n_beads", -1):
        d = np.maximum(u[:, -1], 0.0)
        FR[:, -1] = ch.wall_right_beta * d * np.sqrt(d)
    if n_t >= 2:
        a = _acceleration(v, m.dt, accel_window)
        a[..., m.t < 0] = 0.0                # at rest before the impact (no noise-driven forces)
        ma = m.masses_kg[None, :, None] * a
        need_l = np.isnan(FL) & ~np.isnan(FR)
        FL = np.where(need_l, np.maximum(ma + FR, 0.0), FL)
        need_r = np.isnan(FR) & ~np.isnan(FL)
        FR = np.where(need_r, np.maximum(FL - ma, 0.0), FR)
    return FL, FR


def _acceleration(v, dt, window):
    """dv/dt along time, m/s^2: Savitzky-Golay cubic derivative (central difference for window 3)."""
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 3 or window % 2 == 0:
        raise ValueError(f"accel_window={window!r}; need an odd number of samples >= 3")
    if v.shape[-1] < window or window == 3:
        return np.gradient(v, dt, axis=-1)
    # Savitzky-Golay on traces without gaps; a trace with NaN (a missing particle in a
    # repetition, samples outside a shot's record) gets the central difference, which keeps
    # NaN local instead of failing the whole map.
    finite = np.all(np.isfinite(v), axis=-1)
    a = np.gradient(v, dt, axis=-1)
    if finite.any():
        a[finite] = scipy.signal.savgol_filter(v[finite], window, 3, deriv=1, delta=dt, axis=-1, mode="interp")
    return a


def _half_potential(F, beta):
    """1/5 beta delta^{5/2} = 1/5 F delta with delta = (F/beta)^{2/3}, J."""
    with np.errstate(invalid="ignore", divide="ignore"):
        b = beta[None, :, None]
        d = np.where(F > 0, (np.maximum(F, 0.0) / b) ** (2.0 / 3.0), 0.0)
        return 0.2 * np.maximum(F, 0.0) * d


def particle_energy(surface_map, *, kinetic_only=False, accel_window=9):
    """Energy of every particle from its measured velocity (paper supplement I).

    ``E_n = 1/2 M_n v_n^2 + 1/5 beta [u_{n-1}-u_n]_+^{5/2} + 1/5 beta [u_n-u_{n+1}]_+^{5/2}``:
    each particle gets half of the potential of each of its two contacts.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
        With ``chain`` (Hertz coefficients of every contact, the striker and wall ones
        included) or at least ``bead_beta`` (then only the contacts between map particles count).
    kinetic_only : bool
        Return ``1/2 M v^2`` only.
    accel_window : int
        Samples of the acceleration estimate for contacts from Newton's law
        (:func:`contact_forces`).

    Returns
    -------
    E : ndarray, shape (n_rep, n_p, n_t), J
        NaN for a missing trace.

    Notes
    -----
    Displacements: :func:`displacement` (cumulative trapezoid from rest at t = 0). Contact
    forces: :func:`contact_forces`; a contact's compression is ``(F / beta)^{2/3}``, its half
    potential ``1/5 F delta``. On a simulation this agrees with ``Result.particle_energy()``
    (the striker contact of bead 1 comes from Newton's law on bead 1). Contacts whose force
    stays unknown (no neighbour on either side, no coefficients) add nothing; a warning says so.

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> t = np.linspace(0, 1e-3, 11); v = np.full((1, 2, 11), 0.5)
    >>> m = SurfaceMap(t, [1, 2], v, [0, 0.02], [0.028, 0.028], [True, True], 0.5, 0.5, bead_beta=[1e10])
    >>> float(particle_energy(m, kinetic_only=True)[0, 0, 0])   # 1/2 * 0.028 * 0.5**2
    0.0035
    """
    m = surface_map
    v = np.asarray(m.v, dtype=float)
    ek = 0.5 * m.masses_kg[None, :, None] * v * v
    if kinetic_only:
        return ek
    FL, FR = contact_forces(m, accel_window=accel_window)
    bl, br = _edge_betas(m)
    pl = _half_potential(np.where(np.isnan(bl)[None, :, None], 0.0, FL), np.where(np.isnan(bl), 1.0, bl))
    pr = _half_potential(np.where(np.isnan(br)[None, :, None], 0.0, FR), np.where(np.isnan(br), 1.0, br))
    lost = (np.isnan(FL) & np.isfinite(bl)[None, :, None]) | (np.isnan(FR) & np.isfinite(br)[None, :, None])
    lost &= ~np.isnan(v)
    if lost.any():
        warnings.warn(f"{int(lost.any(axis=-1).sum())} trace(s) have a contact whose force is unknown (no "
                      f"measured neighbour on either side); its potential is counted as zero", RuntimeWarning,
                      stacklevel=2)
    e = ek + np.nan_to_num(pl) + np.nan_to_num(pr)
    return np.where(np.isnan(v), np.nan, e)


# -------------------------------------------------------------------------------- leading pulse
@dataclass
class EnergyCurve(KeyAccess):
    """Leading-pulse energy over time (result of :func:`leading_pulse_energy`).

    Attributes
    ----------
    t_s : ndarray, shape (n_t,), s
        The map's time grid.
    mean, std : ndarray, shape (n_t,)
        Mean and standard deviation (ddof=1) over repetitions of the normalized energy E/E0
        (dimensionless); NaN where fewer than 1 (mean) or 2 (std) repetitions contribute.
    n : ndarray of int, shape (n_t,)
        Contributing repetitions per time.
    curves : ndarray, shape (n_rep, n_t)
        One normalized curve per repetition (NaN before the pulse is found, after the window
        reached the wall, or where a particle of the window is missing).
    centre : ndarray, shape (n_rep, n_t)
        Particle number at the window centre (the tracked leading peak); NaN where none.
    n_particles : int
        Particles summed (``window`` is its deprecated name).
    E0_J : ndarray, shape (n_rep, n_p), J
        Impact energy each particle's energy was divided by.
    ci_low, ci_high : ndarray, shape (n_t,), or None
        Percentile bootstrap interval of the mean over repetitions (when requested).
    ci_level : float or None
    """

    t_s: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    n: np.ndarray
    curves: np.ndarray
    centre: np.ndarray
    n_particles: int
    E0_J: np.ndarray
    ci_low: np.ndarray | None = None
    ci_high: np.ndarray | None = None
    ci_level: float | None = None

    window = deprecated_attribute("window", "n_particles")

    def __repr__(self):
        return _energy_repr(self)

    def plot(self, ax=None, *, sim=None, **kw):
        """Draw the curve with its error bars (:func:`ldvkit.plot.energy`); returns the Axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: a new pyplot figure (:func:`ldvkit.plot.notebook_axes`).
        sim : EnergyCurve or (t_s, E/E0) pair, optional
            The simulated curve drawn beside it (solid).
        **kw
            Passed to :func:`ldvkit.plot.energy` (``n_bars``, ``label``, ``sim_label``).
        """
        from .. import plot  # lazy: matplotlib (~0.5 s) only to draw; plot sits above analysis
        if sim is not None:
            st, se = (sim.t_s, sim.mean) if isinstance(sim, EnergyCurve) else sim
            kw.setdefault("sim_t", st)
            kw.setdefault("sim_energy", se)
        return plot.energy(self.t_s, self.mean, self.std, self.n, ax=plot.notebook_axes(ax), **kw)

    def at(self, t) -> EnergyPoint:
        """E/E0 (mean, std, n) at the grid time nearest `t` (s)."""
        i = int(np.argmin(np.abs(np.asarray(self.t_s) - float(t))))
        return EnergyPoint(float(self.t_s[i]), float(self.mean[i]), float(self.std[i]), int(self.n[i]),
                           int(self.n[i]))

    def last(self, min_n=None) -> EnergyPoint | None:
        """E/E0 at the last time where at least `min_n` repetitions contribute (default: all that contribute
        anywhere); the report quotes this (:func:`quote_energy`)."""
        return quote_energy(self.t_s, self.mean, self.std, self.n, min_n=min_n)

    def to_dict(self):
        """``{t_s, mean, std, n}`` as JSON-ready lists (NaN -> None), the ``energy`` entry of summary.json."""
        def clean(a):
            return [None if not np.isfinite(x) else float(x) for x in np.asarray(a, dtype=float)]
        return {"t_s": clean(self.t_s), "mean": clean(self.mean), "std": clean(self.std),
                "n": [int(x) for x in self.n]}


@dataclass(frozen=True)
class EnergyPoint:
    """E/E0 at one time: ``mean``, ``std`` (ddof=1, NaN with fewer than 2 repetitions), ``n`` repetitions, at
    ``t_s`` (s); ``min_n`` is the repetition count the quote asked for (:func:`quote_energy`)."""

    t_s: float
    mean: float
    std: float
    n: int
    min_n: int

    def __repr__(self):
        return f"EnergyPoint(E/E0 = {_pm(self.mean, self.std, '.4g')} (n = {self.n}) at {self.t_s * 1e3:.4g} ms)"


def quote_energy(t_s, mean, std, n, *, min_n=None) -> EnergyPoint | None:
    """The E/E0 a paper can quote: at the last time where at least `min_n` repetitions contribute.

    Parameters
    ----------
    t_s, mean, std, n : array_like, shape (n_t,)
        An energy curve (:class:`EnergyCurve`, or summary.json ``energy``).
    min_n : int, optional
        Default: every repetition that contributes anywhere (``max(n)``), and at least 2 when there are 2
        or more (a quote never rests on 2 of 5 repetitions, nor carries a spread from one).

    Returns
    -------
    EnergyPoint or None
        None when no time has `min_n` contributing repetitions.

    Examples
    --------
    >>> p = quote_energy([0.0, 1e-3, 2e-3], [1.0, 0.9, 0.8], [0.01, 0.02, float("nan")], [3, 3, 1])
    >>> p.t_s, p.mean, p.n
    (0.001, 0.9, 3)
    """
    t = np.asarray(t_s, dtype=float)
    m = np.asarray([np.nan if x is None else x for x in mean], dtype=float)
    sd = np.asarray([np.nan if x is None else x for x in std], dtype=float)
    k = np.asarray(n, dtype=int)
    if k.size == 0 or k.max() <= 0:
        return None
    need = int(k.max()) if min_n is None else int(min_n)
    idx = np.flatnonzero((k >= need) & np.isfinite(m))
    if idx.size == 0:
        return None
    i = int(idx[-1])
    return EnergyPoint(float(t[i]), float(m[i]), float(sd[i]), int(k[i]), need)


def _energy_repr(e):
    n = np.asarray(e.n)
    head = ""
    if n.size and n.max() > 0:
        # the headline: the last time at which every contributing repetition is still there
        i = int(np.flatnonzero(n == n.max())[-1])
        head = (f"; E/E0 = {_pm(e.mean[i], e.std[i], '.3g')} (n = {int(n[i])}) at {e.t_s[i] * 1e3:.3g} ms, "
                f"the last time all {int(n.max())} contribute")
    reps = _count(np.shape(e.curves)[0], "repetition")
    return (f"EnergyCurve({e.n_particles} particles, {reps} x {np.size(e.t_s)} times "
            f"{_finite_range(e.t_s, 1e3, '.3g', 'ms')}, n = {_int_range(n[n > 0]) if (n > 0).any() else 0}{head})")


def _E0(surface_map, E0_J):
    m = surface_map
    shape = (m.n_rep, m.n_p)
    if E0_J is not None:
        e = float(E0_J)
        if not (e > 0 and np.isfinite(e)):
            raise ValueError(f"E0_J={E0_J!r} J; need a finite value > 0")
        return np.full(shape, e)
    if m.striker_mass_kg is None:
        raise AnalysisError("the map has no striker_mass_kg, so E0 = 1/2 M0 v0^2 is unknown; pass E0_J")
    nominal = m.E0_J
    if m.stitching == "raw":
        v0 = m.striker_velocity_m_s
        e = 0.5 * m.striker_mass_kg * v0 ** 2
        unknown = ~np.isfinite(e) & ~m.missing
        if unknown.any():
            warnings.warn(f"{int(unknown.sum())} shot(s) of the raw map have no striker velocity; their energy is "
                          f"normalized by the nominal E0 = {nominal:.4g} J", RuntimeWarning, stacklevel=3)
        return np.where(np.isfinite(e), e, nominal)
    if not (np.isfinite(nominal) and nominal > 0):
        raise AnalysisError(f"nominal E0 = {nominal!r} J (v0_nominal={m.v0_nominal!r} m/s); pass E0_J")
    return np.full(shape, nominal)


def pulse_energy_particles(surface_map) -> int:
    """Particles summed for the leading-pulse energy of this chain (the physics policy, written once).

    9 (:data:`N_PARTICLES_R1`) for a first-resonance chain (light/heavy mass ratio in
    :data:`R1_MASS_RATIOS`, R1: its beating packet is wider), else 7 (:data:`N_PARTICLES`), as in the
    paper's supplement. The ratio is the median light mass over the median heavy mass, so a sensor
    bead's different mass does not count.

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap, sim.Chain, ldvkit.experiment.ChainSpec or ldvkit.Experiment
        A map (its ``masses_kg``, kg, and ``heavy``), or the chain itself: a :class:`sim.Chain`
        (``masses``, ``heavy``), an experiment's chain or the experiment.

    Returns
    -------
    int

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> def chain(ratio):
    ...     m = np.where(np.arange(10) % 2 == 0, 0.028, 0.028 * ratio)
    ...     return SurfaceMap(np.arange(3) * 1e-6, np.arange(1, 11), np.zeros((1, 10, 3)), np.arange(10) * 0.02,
    ...                       m, np.arange(10) % 2 == 0, 0.94, 0.94)
    >>> pulse_energy_particles(chain(0.59)), pulse_energy_particles(chain(0.34)), pulse_energy_particles(chain(1))
    (9, 7, 7)
    """
    m, h = _masses_heavy(surface_map)
    if h.any() and (~h).any():
        ratio = float(np.median(m[~h]) / np.median(m[h]))
        if R1_MASS_RATIOS[0] <= ratio <= R1_MASS_RATIOS[1]:
            return N_PARTICLES_R1
    return N_PARTICLES


def pulse_energy_at(energy, particle, *, n_particles=N_PARTICLES):
    """Leading-pulse energy at particle P: the sum of the `n_particles` particle energies centred on P.

    Parameters
    ----------
    energy : ndarray, shape (n_p, ...)
        Energy of each particle (J, or E/E0), particle 1 first (e.g. :meth:`sim.Result.particle_energy` at
        the sample of P's first-passage peak, or :func:`particle_energy` of one repetition).
    particle : int
        P, 1-based.
    n_particles : int
        Odd number of particles summed: 7 (paper), 9 for the R1 beating packet (:func:`pulse_energy_particles`
        chooses for a chain).

    Returns
    -------
    ndarray or float, shape ``energy.shape[1:]``
        Sum over particles ``P - n_particles // 2 .. P + n_particles // 2``.

    Raises
    ------
    ValueError
        An even or < 1 `n_particles`, or a window that does not fit the particles.

    Examples
    --------
    >>> float(pulse_energy_at(np.arange(1.0, 11.0), 5))          # particles 2..8
    35.0
    """
    n = n_particles
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or n % 2 == 0:
        raise ValueError(f"n_particles={n!r}; need an odd number of particles >= 1 (7, or 9 for R1)")
    e = np.asarray(energy)
    h = n // 2
    p = int(particle)
    if not (h + 1 <= p <= e.shape[0] - h):
        raise ValueError(f"the {n}-particle window around particle {p} does not fit {e.shape[0]} particles; need "
                         f"{h + 1} <= P <= {e.shape[0] - h}")
    return np.sum(e[p - 1 - h:p + h], axis=0)


def _masses_heavy(obj):
    """(masses in kg, heavy flags) of a map, a sim.Chain, a ChainSpec or an Experiment."""
    if hasattr(obj, "masses_kg") and not callable(obj.masses_kg):          # SurfaceMap
        return np.asarray(obj.masses_kg, dtype=float), np.asarray(obj.heavy, dtype=bool)
    if hasattr(obj, "masses") and hasattr(obj, "heavy"):                   # sim.Chain
        return np.asarray(obj.masses, dtype=float), np.asarray(obj.heavy, dtype=bool)
    if hasattr(obj, "to_sim"):                                             # ldvkit.experiment.ChainSpec
        return _masses_heavy(obj.to_sim())
    if hasattr(obj, "chain") and hasattr(obj.chain, "to_sim"):             # ldvkit.Experiment
        return _masses_heavy(obj.chain.to_sim())
    raise TypeError(f"pulse_energy_particles needs a SurfaceMap, a sim.Chain, a ChainSpec or an Experiment; "
                    f"got {type(obj).__name__}")


def leading_pulse_energy(surface_map, *, n_particles=N_PARTICLES, fraction=0.3, noise_sigmas=5.0,
                         kinetic_only=False, E0_J=None, ci=None, n_boot=2000, seed=None, window=None):
    """Energy carried by the leading pulse over time, normalized by the impact energy (paper Fig. 4).

    Parameters
    ----------
    surface_map : ldvkit.SurfaceMap
        Consecutive particles from the impact end.
    n_particles : int
        Odd number of particles summed, centred on the leading peak: 7 (paper), 9 for the R1
        beating packet (:func:`pulse_energy_particles` chooses for a chain).
    fraction : float
        Leading-peak threshold, a fraction of the largest velocity along the chain (see Notes).
    noise_sigmas : float
        On measured maps (pre-impact samples at t < 0), peaks must also exceed this many
        baseline noise sigmas of their trace.
    kinetic_only : bool
        Sum kinetic energy only.
    E0_J : float, optional, J
        Override the normalization.
    ci : float, optional
        Confidence level in (0, 1) of a percentile bootstrap interval of the mean over repetitions.
    n_boot : int
        Bootstrap resamples.
    seed : int or numpy.random.Generator, optional
    window : int, optional
        Deprecated name of `n_particles` (a "window" is a taper elsewhere in ldvkit).

    Returns
    -------
    EnergyCurve

    Raises
    ------
    ValueError
        Even or < 1 `n_particles`, ``ci`` outside (0, 1).
    AnalysisError
        (a ValueError) More particles summed than the map holds, non-consecutive particles, unknown E0.

    Notes
    -----
    *Leading peak*: at each time, among particles whose velocity is a local maximum along the
    chain, exceeds ``fraction`` of the current maximum along the chain and (measured data)
    ``noise_sigmas`` noise sigmas, the front-most; tracked as a running maximum so it moves
    forward monotonically (:func:`ldvkit.analysis._tracking.leading_peak`). It is not the
    particle of largest energy, which jumps into the tail or to the wall reflection.

    The window is ``centre - window//2 .. centre + window//2`` (clipped at the first particle).
    The curve stops (NaN) once the window reaches the last particle of the map (the wall, or
    the last measured particle). Each particle's energy (:func:`particle_energy`) is divided
    by E0 = 1/2 M0 v0^2 before summing: the nominal E0 for a rescaled or simulated map, each
    shot's own E0 for a raw map (DESIGN.md, stitching rule).

    Memory: one repetition, and within it one block of particles
    (:data:`~ldvkit._blocks.BLOCK_VALUES` values, with a neighbour on each side for the
    contacts), at a time; the window sums come from a cumulative sum along particles carried from block
    to block. Beyond the map the temporaries are a few tens of MB and the outputs ``(n_rep, n_t)``.

    Examples
    --------
    A one-particle pulse moving one particle per sample (kinetic energy 1/2 M v^2 = E0 / 2):

    >>> import numpy as np
    >>> from ldvkit import SurfaceMap
    >>> v = np.zeros((1, 20, 20)); v[0, np.arange(20), np.arange(20)] = 1.0
    >>> m = SurfaceMap(np.arange(20) * 1e-6, np.arange(1, 21), v, np.arange(20) * 0.019, np.full(20, 0.5),
    ...                np.ones(20, bool), 1.0, 1.0, striker_mass_kg=1.0)
    >>> ec = leading_pulse_energy(m, kinetic_only=True)
    >>> float(ec.mean[5]), float(ec.centre[0, 5]), int(np.isfinite(ec.mean).sum())   # stops at centre 16
    (0.5, 6.0, 16)
    """
    m = surface_map
    if window is not None:
        warn_deprecated("leading_pulse_energy(window=...)", "leading_pulse_energy(n_particles=...)")
        n_particles = window
    window = n_particles
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1 or window % 2 == 0:
        raise ValueError(f"n_particles={window!r} (the energy window); need an odd number of particles >= 1 "
                         "(7, or 9 for R1)")
    if window > m.n_p:
        raise AnalysisError(f"n_particles={window} (the energy window) is more than the map holds "
                            f"({m.n_p} particles)")
    if m.n_p > 1 and np.any(np.diff(m.particles) != 1):
        gap = int(np.flatnonzero(np.diff(m.particles) != 1)[0])
        raise AnalysisError(f"leading_pulse_energy needs consecutive particles; the map jumps from particle "
                         f"{m.particles[gap]} to {m.particles[gap + 1]}")
    if ci is not None and not (0.0 < ci < 1.0):
        raise ValueError(f"ci={ci!r}; need a confidence level in (0, 1), e.g. 0.95")
    e0 = _E0(m, E0_J)
    sig = noise_sigma(m)
    floor = noise_sigmas * sig if np.any(sig > 0) else None
    h = window // 2
    curves = np.full((m.n_rep, m.n_t), np.nan)
    centre = np.full((m.n_rep, m.n_t), np.nan)
    per = block_length(m.n_t)
    cols = np.arange(m.n_t)
    # one repetition at a time, and within it one block of particles at a time: the energy's temporaries
    # (displacement, forces, E) scale with a block, not the map (issue 9, scale). The windowed sum is a
    # cumulative sum along particles, carried from block to block (the same additions in the same order)
    for r in range(m.n_rep):
        idx = leading_peak(m.v[r], fraction=fraction, floor=None if floor is None else floor[r])   # (n_t,)
        stopped = idx + h >= m.n_p - 1
        valid = (idx >= 0) & ~stopped
        lo = np.clip(idx - h, 0, m.n_p)
        hi = np.clip(idx + h + 1, 0, m.n_p)
        cs_lo = np.zeros(m.n_t)                      # cumulative sums at particle lo and hi (cs[0] = 0)
        cs_hi = np.zeros(m.n_t)
        inside = np.full((m.n_t, window), np.nan)    # each time's window of energies, for the NaN fallback
        carry = np.zeros(m.n_t)
        for j0 in range(0, m.n_p, per):
            j1 = min(j0 + per, m.n_p)
            h0 = max(j0 - 1, 0)                      # the neighbour on each side, for the contacts
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                E = particle_energy(map_view(m, r, h0, min(j1 + 1, m.n_p)), kinetic_only=kinetic_only)[0]
            En = E[j0 - h0:j1 - h0] / e0[r, j0:j1, None]
            del E
            cs = np.cumsum(np.concatenate([carry[None], En]), axis=0)   # cs[j0 .. j1]; NaN propagates
            carry = cs[-1]
            for ii, cs_at in ((lo, cs_lo), (hi, cs_hi)):
                here = (ii >= j0) & (ii <= j1)
                cs_at[here] = cs[ii[here] - j0, cols[here]]
            for j in range(j0, j1):
                here = (lo <= j) & (j < hi)
                inside[here, j - lo[here]] = En[j - j0, here]
            del En, cs
        s = cs_hi - cs_lo
        # a NaN anywhere before the window poisons the cumulative sum: recompute those directly
        bad = valid & ~np.isfinite(s)
        for ti in np.flatnonzero(bad):
            s[ti] = np.sum(inside[ti, :hi[ti] - lo[ti]])
        curves[r] = np.where(valid, s, np.nan)
        centre[r] = np.where(valid, m.particles[np.clip(idx, 0, m.n_p - 1)], np.nan).astype(float)
    mean, std, n = nan_stats(curves, axis=0)          # the one rule: std only where n >= 2
    out = EnergyCurve(m.t.copy(), mean, std, n.astype(int), curves, centre, int(window), e0)
    if ci is not None:
        out.ci_low, out.ci_high = _bootstrap_mean(curves, ci, n_boot, seed)
        out.ci_level = float(ci)
    return out


def _bootstrap_mean(curves, ci, n_boot, seed):
    """Percentile bootstrap of the mean over repetitions (axis 0), NaN-aware, per time."""
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 10:
        raise ValueError(f"n_boot={n_boot!r}; need an integer >= 10")
    rng = np.random.default_rng(seed)
    n_rep = curves.shape[0]
    lo = np.full(curves.shape[1], np.nan)
    hi = np.full(curves.shape[1], np.nan)
    if n_rep < 2:
        return lo, hi
    pick = rng.integers(0, n_rep, size=(n_boot, n_rep))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        boot = np.nanmean(curves[pick], axis=1)                  # (n_boot, n_t)
        enough = np.sum(np.isfinite(curves), axis=0) >= 2
        q = np.nanpercentile(boot, [50 * (1 - ci), 50 * (1 + ci)], axis=0)
    lo = np.where(enough, q[0], np.nan)
    hi = np.where(enough, q[1], np.nan)
    return lo, hi
