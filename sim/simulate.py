"""Integrate a struck Hertzian chain: input validation around the numba kernels."""

from __future__ import annotations

import math

import numpy as np

from . import _laws
from .chain import Chain, paper_chain
from .dissipation import Dissipation, kernel_arguments
from .result import Result, Striker, _finite, _system

__all__ = ["simulate", "warmup", "contact_time", "METHODS", "DT_FRACTION"]

#: Integrators: name -> force evaluations per step.
METHODS = {"rk4": 4, "rkn4": 3, "verlet": 1}

#: dt must not exceed this fraction of the shortest Hertz contact time.
DT_FRACTION = 1.0 / 50.0

_HERTZ_TAU = 2.9432  # contact duration = 2.9432 * delta_max / v for a Hertz impact

#: A dissipative run other than the dashpot integrates its first START_STEPS steps at dt / START_REFINE (simulate).
START_STEPS = 10
START_REFINE = 10


def _sub_stepped_start(dissipation):
    """True when the run's first steps are sub-stepped: a ``dissipation`` that dissipates and whose law is not the
    dashpot (with or without drag: the dashpot is today's, bit for bit, and a weak drag tends to it)."""
    return dissipation is not None and not dissipation.lossless and dissipation.law != "dashpot"


def contact_time(chain, striker=None, velocity=None, precompression=None):
    """Shortest contact time scale (s) over the chain's contacts.

    For each contact with reduced mass m* (the bead's mass for a wall) and coefficient beta, the
    Hertz impact at relative velocity ``velocity`` lasts
    ``tau = 2.9432 delta_m / v`` with ``delta_m = (5 m* v^2 / (4 beta))^(2/5)``; with a static
    ``precompression`` F0 the linearised half period ``pi sqrt(m*/k)``, ``k = 3/2 beta^(2/3) F0^(1/3)``
    also counts. Returns ``inf`` when nothing sets a time scale.

    Parameters
    ----------
    chain : Chain
    striker : Striker, optional
        Resolved striker; its velocity is the default ``velocity``.
    velocity : float, m/s, optional
    precompression : float, N, optional
    """
    has = striker is not None
    m, beta, off, fext, c, mask = _system(chain, striker, None, None, None)
    pad = np.concatenate([[np.inf], m, [np.inf]])
    left, right = pad[:-1], pad[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        mstar = np.where(np.isinf(left), right, np.where(np.isinf(right), left, left * right / (left + right)))
    mstar = mstar[mask]
    b = beta[mask]
    tau = math.inf
    v = velocity if velocity is not None else (striker.velocity if has else None)
    if v is not None and v > 0 and b.size:
        dm = (5.0 * mstar * v * v / (4.0 * b)) ** 0.4
        tau = min(tau, float(np.min(_HERTZ_TAU * dm / v)))
    if precompression and b.size:
        k = 1.5 * b ** (2.0 / 3.0) * float(precompression) ** (1.0 / 3.0)
        tau = min(tau, float(np.min(math.pi * np.sqrt(mstar / k))))
    return tau


def _per_contact(x, n, name, unit):
    arr = np.array(x, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = arr.ravel()
    if arr.size != n:
        raise ValueError(f"{name} has {arr.size} values; need one per contact ({n}, DESIGN order) or a scalar")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite ({unit})")
    return arr


def simulate(chain, t_end=20e-3, striker=Striker(), *, initial_velocity=None, initial_gap=None,
             precompression=None, dt=1e-7, method="rk4", sample_rate=1e6, damping=None, dissipation=None,
             progress=False):
    """Simulate a Hertzian chain, by default struck at bead 1.

    Equations of motion (paper supplement eq. S1), bodies counted from the impact end:
    ``M_n u_n'' = F_{n-1} - F_n`` with ``F_n = beta_n [u_n - u_{n+1} + off_n]_+^{3/2}``.

    Parameters
    ----------
    chain : Chain
    t_end : float, s
        Last sample time (> 0). Samples at ``t = k / sample_rate``, ``k = 0 .. floor(t_end fs)``.
    striker : Striker or None
        At t = 0 the striker touches bead 1 with velocity ``striker.velocity``, beads at rest.
        ``radius=None``: bead 1's radius. None: no striker (give ``initial_velocity``).
    initial_velocity : array_like, shape (n_beads,), m/s, optional
        Bead velocities at t = 0 (default all zero).
    initial_gap : float or array_like, shape (n_contacts,), m, optional
        Gap (>= 0) per contact in DESIGN order (left wall, striker, beads..., right wall);
        a contact closes once its compression exceeds the gap. Not with ``precompression``.
    precompression : float, N, optional
        Static compressive force F0 (> 0) on every bead and wall contact (not the striker's): the
        chain starts in its compressed equilibrium (u = 0), held by the walls or, at an end without a
        wall, by a constant external force F0 on the end bead.
    dt : float, s
        Time step; at most 1/50 of the shortest Hertz contact time (:func:`contact_time`). It is
        reduced, if needed, to divide ``1 / sample_rate`` exactly (``Result.dt`` is the step used).
    method : {"rk4", "rkn4", "verlet"}
        "rk4" classical Runge-Kutta (the paper's choice, 4 force evaluations a step); "rkn4"
        Dormand-El-Mikkawy-Prince RKN4(3)4FM Runge-Kutta-Nystrom, first-same-as-last (3 a step;
        as accurate as rk4, see benchmarks/README.md); "verlet" velocity Verlet (1 a step,
        second order, symplectic).
    sample_rate : float, Hz
        Output sampling rate fs, at most 1/dt; only samples are stored.
    damping : float or array_like (n_contacts,), N s/m, optional
        Dashpot per contact: while a contact is closed its force is
        ``beta d^{3/2} + c (v_n - v_{n+1})``, clipped at zero (a contact never pulls). Only with
        ``method="rk4"``. Off (None) by default. The shorthand of
        ``dissipation=Dissipation("dashpot", c=damping)`` (bit for bit the same result).
    dissipation : Dissipation, optional
        A dissipative contact law on every contact and/or on-site drag (:class:`sim.Dissipation`); only with
        ``method="rk4"``, not with ``damping``. The dissipated work is integrated with the same RK4 stages
        (``Result.dissipated_energy()``), so ``Result.energy_error()`` checks the ledger
        ``E_mech + W = E0``. Unless the law is the dashpot, the run's first 10 steps are taken at ``dt / 10``
        (Notes).
    progress : bool
        Show a tqdm bar (the integration runs in chunks).

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        For a bad value (named, with its valid range): unknown method, non-positive t_end or
        sample_rate, sample_rate > 1/dt, dt above 1/50 of the contact time, wrong-length arrays,
        a striker with a left wall, nothing moving, ``damping`` and ``dissipation`` together, a
        dissipative run with a method other than "rk4".

    Notes
    -----
    **Sub-stepped start.** A ``dissipation`` that dissipates, with any law but the dashpot (Kuwabara-Kono,
    Hunt-Crossley, power, hysteretic, drag alone or with one of these), integrates the run's first
    ``START_STEPS = 10`` steps as ``START_REFINE = 10`` steps of ``dt / 10`` each: the same RK4 stages, the
    dissipated work included; the samples stay at ``k / sample_rate`` and ``Result.dt`` the step after them.
    Why: at t = 0 the striker touches bead 1 at zero overlap, so the first steps start on the contact force's
    singular onset (``d^1.5`` rises as ``t^1.5``, Kuwabara-Kono's ``d^0.5 d'`` as ``t^0.5``); RK4's truncation
    error there alone costs the ledger 5.7e-9 of E0 at dt = 1e-7 s, every law alike, and sits in the very first
    steps (sub-stepping the first one removes 95 % of it, the first 10 99.6 %: 2e-11 of E0 left). The rule counts
    steps, not contact times: the onset is self-similar while ``t << tau``, so its error lies in the first steps
    whatever the contact time. Cost: 90 extra steps (0.05 % of the paper's 20 ms run). The lossless kernel, the
    dashpot (``damping=c`` or ``Dissipation("dashpot", ...)``, with or without drag, so that a weak drag tends
    to the dashpot) and a lossless ``Dissipation`` keep the single-step start: results unchanged bit for bit.

    Memory is that of the stored samples: 2 arrays x n_beads x n_t x 8 B (a 1000-bead, 50 ms run
    at 1 MHz: 2 x 1000 x 50001 x 8 B = 0.8 GB). Cost is linear in beads x steps.

    Examples
    --------
    Momentum is conserved until the pulse reaches the wall:

    >>> import sim
    >>> res = sim.simulate(sim.paper_chain("AR1", 40), t_end=1e-3)
    >>> p = res.striker.mass * res.striker_v + res.chain.masses @ res.v
    >>> bool(abs(p[-1] / p[0] - 1) < 1e-12)
    True
    """
    if not isinstance(chain, Chain):
        raise ValueError(f"chain must be a sim.Chain, got {type(chain).__name__}")
    if method not in METHODS:
        raise ValueError(f"Unknown method: {method!r}; use one of {', '.join(map(repr, METHODS))}")
    t_end = _finite(t_end, "t_end", "s")
    if t_end <= 0:
        raise ValueError(f"t_end={t_end!r} s; need > 0")
    dt = _finite(dt, "dt", "s")
    if dt <= 0:
        raise ValueError(f"dt={dt!r} s; need > 0")
    fs = _finite(sample_rate, "sample_rate", "Hz")
    if fs <= 0:
        raise ValueError(f"sample_rate={sample_rate!r} Hz; need > 0")
    if fs > 1.0 / dt * (1 + 1e-9):
        raise ValueError(f"sample_rate={fs:g} Hz is above 1/dt = {1 / dt:g} Hz; need sample_rate <= 1/dt")
    if striker is not None:
        if not isinstance(striker, Striker):
            raise ValueError(f"striker must be a sim.Striker or None, got {type(striker).__name__}")
        if chain.wall_left:
            raise ValueError("a left wall and a striker together are refused; set wall_left=False or striker=None")
        striker = striker.resolved(chain)
    n = chain.n_beads
    n_contacts = chain.n_contacts(striker)
    v_init = np.zeros(n)
    if initial_velocity is not None:
        v_init = np.array(initial_velocity, dtype=float).ravel()
        if v_init.size != n:
            raise ValueError(f"initial_velocity has {v_init.size} values; need one per bead ({n}), m/s")
        if not np.all(np.isfinite(v_init)):
            raise ValueError("initial_velocity must be finite (m/s)")
    gap = None
    if initial_gap is not None:
        gap = _per_contact(initial_gap, n_contacts, "initial_gap", "m")
        if np.any(gap < 0):
            raise ValueError(f"initial_gap has a negative value {float(gap.min())!r} m; gaps must be >= 0 "
                             "(use precompression for overlap)")
    if precompression is not None:
        precompression = _finite(precompression, "precompression", "N")
        if precompression < 0:
            raise ValueError(f"precompression={precompression!r} N; need >= 0")
        if precompression == 0:
            precompression = None
    if precompression is not None and gap is not None and np.any(gap > 0):
        raise ValueError("initial_gap and precompression together are not supported")
    damp = None
    if damping is not None:
        damp_arr = _per_contact(damping, n_contacts, "damping", "N s/m")
        if np.any(damp_arr < 0):
            raise ValueError(f"damping has a negative value {float(damp_arr.min())!r} N s/m; need >= 0")
        if method != "rk4":
            raise ValueError(f"damping is only implemented for method='rk4', not {method!r}")
        damp = float(damping) if np.ndim(damping) == 0 else damp_arr
    if dissipation is not None:
        if damping is not None:
            raise ValueError("give damping (the dashpot shorthand) or dissipation, not both")
        if not isinstance(dissipation, Dissipation):
            raise ValueError(f"dissipation must be a sim.Dissipation or None, got {type(dissipation).__name__}")
        if method != "rk4":
            raise ValueError(f"dissipation is only implemented for method='rk4', not {method!r}")
        if dissipation.law == "dashpot":
            damp = dissipation.c
    elif damp is not None and np.ndim(damp) == 0:
        dissipation = Dissipation("dashpot", c=damp)
    vmax = np.max(np.abs(v_init)) if n else 0.0
    if striker is None and vmax == 0 and precompression is None:
        raise ValueError("nothing moves: give a striker or a nonzero initial_velocity")
    v_ref = max(striker.velocity if striker is not None else 0.0, 2.0 * vmax)
    tau = contact_time(chain, striker, velocity=v_ref if v_ref > 0 else None, precompression=precompression)
    if dt > DT_FRACTION * tau:
        raise ValueError(f"dt={dt:g} s is not small against the shortest contact time {tau:.3g} s; "
                         f"need dt <= {DT_FRACTION * tau:.3g} s (1/50 of it)")

    # sampling grid; dt divides the sample interval
    ts = 1.0 / fs
    n_sub = max(1, int(math.ceil(ts / dt * (1 - 1e-12))))
    h = ts / n_sub
    n_t = int(math.floor(t_end * fs * (1 + 1e-12))) + 1

    m, beta, off, fext, c, mask = _system(chain, striker, gap, precompression, damp)
    k = m.size
    invm = np.zeros(k + 2)
    invm[1:-1] = 1.0 / m
    fext_p = np.zeros(k + 2)
    fext_p[1:-1] = fext
    u = np.zeros(k + 2)
    v = np.zeros(k + 2)
    first = int(striker is not None)
    v[1 + first:k + 1] = v_init
    if striker is not None:
        v[1] = striker.velocity
    out_u = np.empty((k, n_t))
    out_v = np.empty((k, n_t))
    out_u[:, 0] = u[1:-1]
    out_v[:, 0] = v[1:-1]

    track = not (np.any(off > 0) or np.any(fext != 0))
    lossy = damp is not None or dissipation is not None
    out_w = work = None
    if lossy:
        if dissipation is not None:
            code, args = kernel_arguments(dissipation, beta, m, striker is not None)
        else:                                   # damping per contact (array): the dashpot, c from _system
            code, args = _laws.LAW_DASHPOT, (c, 0.0, 0.0, 0.0, 1.0, 0, None, None)
        out_w = np.zeros(n_t)
        work = np.zeros(k + 1)

    from . import _kernels      # lazy: numba (~0.4 s to import) only when a chain is integrated, not for `import sim`

    if lossy:
        lossy_kern = _kernels.lossy_kernel(code, args[5])

    def step(n_samples, col0, refine=1):  # refine > 1: lossy kernels only
        if lossy:
            lossy_kern(u, v, work, beta, off, *args, fext_p, invm, h / refine, n_sub * refine, n_samples, out_u,
                       out_v, out_w, col0, track)
        else:
            kern = {"rk4": _kernels.run_rk4, "rkn4": _kernels.run_rkn4, "verlet": _kernels.run_verlet}[method]
            kern(u, v, beta, off, fext_p, invm, h, n_sub, n_samples, out_u, out_v, col0, track)

    col = 1
    if _sub_stepped_start(dissipation) and n_t > 1:
        # the first START_STEPS steps at h / START_REFINE: the contacts' singular onset at t = 0 (docstring, Notes)
        whole = min(START_STEPS // n_sub, n_t - 1)
        if whole:
            step(whole, col, START_REFINE)
            col += whole
        part = START_STEPS - whole * n_sub
        if part > 0 and col < n_t:      # within the next sample: the fine steps into scratch, then the rest at h
            lossy_kern(u, v, work, beta, off, *args, fext_p, invm, h / START_REFINE, part * START_REFINE, 1,
                       np.empty((k, 1)), np.empty((k, 1)), np.empty(1), 0, track)
            lossy_kern(u, v, work, beta, off, *args, fext_p, invm, h, n_sub - part, 1, out_u, out_v, out_w, col,
                       track)
            col += 1
    remaining = n_t - col
    if progress and remaining > 0:
        from tqdm import tqdm  # lazy: only for a progress bar (not loaded by `import sim` or a sweep worker)

        chunk = max(1, remaining // 200)
        with tqdm(total=remaining, unit="sample", desc=f"sim {method}", leave=False) as bar:
            while col < n_t:
                nn = min(chunk, n_t - col)
                step(nn, col)
                col += nn
                bar.update(nn)
    elif remaining > 0:
        step(remaining, col)

    t = np.arange(n_t) / fs
    if striker is not None:
        su, sv, bu, bv = out_u[0].copy(), out_v[0].copy(), out_u[1:], out_v[1:]
    else:
        su = sv = None
        bu, bv = out_u, out_v
    return Result(t, bu, bv, su, sv, chain, striker, dt=h, method=method, sample_rate=fs, damping=damp,
                  initial_gap=gap, precompression=precompression, dissipation=dissipation, dissipated=out_w)


def warmup(drag=False):
    """Compile (or load from the numba cache) the kernels once, on a tiny chain.

    Call it in the parent before starting many worker processes so they do not all compile. Every dissipative law
    has its own kernel, with and without drag (the power law two: quarter exponents p = n/4 and any other p); this
    compiles the lossless methods, every law without drag and drag alone. A law combined with drag compiles (then
    loads from the cache) on its first use: ~10-16 s CPU each, which would nearly double a cold warm-up.

    Parameters
    ----------
    drag : bool
        Also every law combined with drag (the dashpot, Kuwabara-Kono, Hunt-Crossley, the power law at a quarter
        exponent and at any other p, the hysteretic law): for a cache meant to hold every kernel (the test suite
        fills it this way in a background process, tests/conftest.py).
    """
    ch = paper_chain("R1", 4)
    for meth in METHODS:
        simulate(ch, t_end=2e-6, method=meth, dt=1e-7)
    res = simulate(ch, t_end=2e-6, damping=1.0)
    res.total_energy()
    laws = (Dissipation("kuwabara-kono", A=1e-7), Dissipation("hunt-crossley", alpha=0.01),
            Dissipation("power", gamma=1.0, p=1.75), Dissipation("power", gamma=1.0, p=1.7),
            Dissipation("hysteretic", eps=0.9))
    for law in laws + (Dissipation(None, drag_tau=1.0),):
        simulate(ch, t_end=2e-6, dissipation=law)
    if drag:                # each law again with drag, the dashpot too (damping=1.0 above is its drag-free kernel)
        for law in (Dissipation("dashpot", c=1.0),) + laws:
            simulate(ch, t_end=2e-6, dissipation=Dissipation(law.law, **law.parameters, drag_tau=1.0))
