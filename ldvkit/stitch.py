"""Stitching: aligned shots -> a SurfaceMap (repetition x particle x time).

Each shot of an LDV experiment measures one particle; once every shot has t = 0 at its impact
(:func:`ldvkit.align.process`), stacking them rebuilds the wave field.  Shots of different impact
velocity are Hertz-rescaled to the nominal by default (DESIGN.md, "Stitching shots of different
impact velocity"): each ok shot's velocity ``v * v_nom / v0`` is placed at ``t * (v0 / v_nom)^(1/5)``,
so the map is one consistent field.  ``rescale=False`` stitches the raw shots.  Shots of unknown v0
are never rescaled and are flagged in the map's provenance.

Simulations convert to the same :class:`SurfaceMap` (:meth:`SurfaceMap.from_result`), so experiment
and simulation are compared with one set of tools.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ._stats import grid_step
from ._version import __version__
from .align import Processed, aligned_trace, hertz_scales
from .surface import SurfaceMap

__all__ = ["SurfaceMap", "stitch", "chain_arrays"]


def chain_arrays(experiment, particles):
    """Positions, masses, heavy flags and neighbour Hertz coefficients of some particles of a chain.

    Parameters
    ----------
    experiment : Experiment
        Its ``chain`` (:class:`ldvkit.experiment.ChainSpec`) is used.
    particles : array_like of int
        1-based particle numbers, increasing.

    Returns
    -------
    positions_m : ndarray, m
        Equilibrium centres from the left surface of bead 1 (touching beads).
    masses_kg : ndarray, kg
    heavy : ndarray of bool
        ``mass >= (min + max) / 2`` over the whole chain.

    All from :meth:`ldvkit.experiment.ChainSpec.to_sim` (:class:`sim.Chain`: one definition of the
    chain's geometry, masses and contacts).
    bead_beta : ndarray, shape (n_p - 1,), N/m^1.5
        Between each listed particle and the next; NaN where they are not neighbours.

    Raises
    ------
    ValueError
        When a particle lies outside the chain.
    """
    c = experiment.chain
    p = np.asarray(particles, dtype=int)
    if p.size and (p.min() < 1 or p.max() > c.n_beads):
        bad = p[(p < 1) | (p > c.n_beads)]
        raise ValueError(f"particle {int(bad[0])} is not in the chain of {c.n_beads} beads "
                         f"({experiment.source or 'experiment.toml'})")
    chain = experiment.chain.to_sim()       # geometry, masses and contacts: sim.Chain only
    idx = p - 1
    beta_all = chain.bead_beta
    bb = np.full(max(p.size - 1, 0), np.nan)
    for j in range(p.size - 1):
        if idx[j + 1] == idx[j] + 1:
            bb[j] = beta_all[idx[j]]
    return chain.positions[idx], chain.masses[idx], chain.heavy[idx], bb


def _sim_chain(experiment):
    try:
        return experiment.chain.to_sim()
    except ImportError:
        return None


def stitch(processed_or_shots, experiment=None, *, rescale: bool = True, v0_nominal: float | None = None,
           provenance: dict | None = None) -> SurfaceMap:
    """Stack aligned shots into a particle-by-time map.

    Parameters
    ----------
    processed_or_shots : Processed or sequence of Shot
        The output of :func:`ldvkit.align.process` (preferred: the Hertz-rescaled traces it computed
        are used as they are, each interpolated once from its own samples), or aligned shots (t = 0 at the impact,
        LDV in m/s) on one common grid (rescaled traces then get NaN where they need times beyond it).
    experiment : Experiment, optional
        Chain (positions, masses, heavy/light, Hertz coefficients), striker mass and nominal v0.
        Default: ``processed.experiment``.  Without one, positions and masses are NaN.
    rescale : bool
        Hertz-rescale every shot of known v0 to `v0_nominal`; False: raw shots.  The map's
        ``stitching`` (and ``provenance["stitching"]``) states the stitching done: ``"rescaled"``
        only when at least one shot was rescaled, ``"raw"`` when none could be (no v0 known) or
        `rescale` is False (``provenance["stitching_requested"]`` keeps what was asked,
        ``provenance["n_rescaled"]`` how many were).
    v0_nominal : float, optional, m/s
        Nominal striker velocity (default ``experiment.striker.velocity_m_s``; without an experiment,
        the mean of the shots' v0).
    provenance : dict, optional
        Extra provenance entries for the map.

    Returns
    -------
    SurfaceMap
        Particles from the first to the last one listed (gaps included, NaN), repetitions the union
        of those listed; ``v`` NaN where no ok shot; ``striker_velocity_m_s`` each trace's own v0
        (NaN where missing or unknown); ``striker_beta`` the experiment's striker-bead 1 contact
        (:attr:`ldvkit.experiment.Experiment.striker_beta`).  Stitching a Processed to its own nominal v0 (the default),
        ``v`` is ``processed.traces`` itself, not a copy (one map-sized array for both; copy it
        before writing into it if the Processed must stay as it was).

    Raises
    ------
    ValueError
        For an empty input, shots on different grids, a duplicate (particle, repetition), an unknown
        nominal v0 when rescaling, or a particle outside the chain.

    Warns
    -----
    UserWarning
        When shots of unknown v0 are stitched unrescaled in a rescaled map.

    Examples
    --------
    A simulated field rescaled to another v0 and stitched back recovers the original:

    >>> import numpy as np
    >>> from ldvkit.shot import Shot
    >>> t = np.arange(-20, 200) * 1e-6
    >>> pulse = lambda t, v0: v0 * np.exp(-0.5 * ((t * (v0 / 0.94) ** 0.2 - 60e-6) / 8e-6) ** 2)
    >>> shots = [Shot(t, {"ldv": pulse(t, v0)}, {"ldv": "m/s"}, {"particle": 1, "repetition": r,
    ...          "striker_velocity_m_s": v0, "ldv_channel": "ldv"}) for r, v0 in ((1, 0.92), (2, 0.96))]
    >>> m = stitch(shots, v0_nominal=0.94)
    >>> bool(np.nanmax(np.abs(m.v[:, 0] - pulse(t, 0.94))) < 1e-3)
    True
    """
    if isinstance(processed_or_shots, Processed):
        proc = processed_or_shots
        exp = experiment if experiment is not None else proc.experiment
        t = np.asarray(proc.t, dtype=float)
        items = list(proc.items)
        delay = float(proc.delay_s)
        shots_meta = [it.raw.meta for it in items]
        # the v0 each shot is rescaled with: the stated one, else its estimate (ldvkit.align.v0)
        shot_v0 = [it.record.v0_m_s for it in items]
        estimated = [it.record.striker_velocity_m_s is None and it.record.v0_estimated_m_s is not None
                     for it in items]
        # a shot numbered beyond the chain is rejected by align.process; it does not stretch the map
        all_p = list(proc.particle_range)
        all_r = list(proc.repetitions)
        base_prov = {"folder": proc.folder, "method": proc.options.get("method"),
                     "interpolation": proc.options.get("interpolation"), "n_records": len(proc.records),
                     "n_ok": len(items), "t_window": list(proc.options.get("t_window", ()))}
        if proc.window is not None:
            base_prov["window"] = proc.window.to_json()
    else:
        proc = None
        shots = list(getattr(processed_or_shots, "shots", processed_or_shots))
        exp = experiment if experiment is not None else getattr(processed_or_shots, "experiment", None)
        if not shots:
            raise ValueError("stitch needs at least one aligned shot; got none")
        t = np.asarray(shots[0].time, dtype=float)
        step = grid_step(t)
        atol = 1e-6 * step if math.isfinite(step) else 0.0
        for s in shots[1:]:
            if s.time.shape != t.shape or not np.allclose(s.time, t, rtol=0, atol=atol):
                raise ValueError(f"{s.label}: its time grid ({s.n_samples} samples from {s.t0:.6g} s) differs from "
                                 f"the first shot's ({t.size} from {t[0]:.6g} s); align the shots onto one grid "
                                 f"(ldvkit.align.process)")
        items, delay = None, 0.0
        shots_meta = [s.meta for s in shots]
        shot_v0 = [m.striker_velocity_m_s for m in shots_meta]
        estimated = [False] * len(shots_meta)
        all_p = [m.particle for m in shots_meta]
        all_r = [m.repetition for m in shots_meta]
        base_prov = {"n_ok": len(shots)}
        for s in shots:
            u = s.units.get(s.meta.ldv_channel)
            if u != "m/s":
                raise ValueError(f"{s.label}: LDV channel {s.meta.ldv_channel!r} is in {u!r}; stitch needs aligned "
                                 f"shots in m/s (ldvkit.align.process)")
    if not shots_meta:
        raise ValueError("stitch: no ok shot to stitch (every shot was rejected)")
    for m in shots_meta:
        if m.particle is None or m.repetition is None:
            raise ValueError(f"{m.source}: shot has no particle/repetition number")
    v0s = list(shot_v0)
    if v0_nominal is None:
        if exp is not None:
            v0_nominal = float(exp.striker.velocity_m_s)
        else:
            known = [v for v in v0s if v is not None and math.isfinite(v) and v > 0]
            if rescale and not known:
                raise ValueError("stitch: the nominal v0 is unknown (no experiment, no shot v0); pass v0_nominal= "
                                 "or rescale=False")
            v0_nominal = float(np.mean(known)) if known else float("nan")
    v0_nominal = float(v0_nominal)
    if rescale and not (math.isfinite(v0_nominal) and v0_nominal > 0):
        raise ValueError(f"v0_nominal = {v0_nominal!r} m/s: expected a positive velocity")

    particles = np.arange(min(all_p), max(all_p) + 1)
    reps = np.array(sorted(set(all_r)), dtype=int)
    p_index = {int(p): i for i, p in enumerate(particles)}
    r_index = {int(r): i for i, r in enumerate(reps)}
    n_t = t.size
    V0 = np.full((reps.size, particles.size), np.nan)
    filled = np.zeros((reps.size, particles.size), dtype=object)
    unrescaled = []
    n_rescaled = n_estimated = 0
    same_target = proc is not None and proc.v0_nominal is not None and math.isclose(
        float(proc.v0_nominal), v0_nominal, rel_tol=0, abs_tol=0)
    # the traces align.process computed (the repetition cross-check's) are the map, as they are
    shape = (reps.size, particles.size, n_t)
    shared = (items is not None and rescale and same_target and proc.traces is not None
              and proc.traces.shape == shape and list(proc.particle_range) == list(particles)
              and list(proc.repetitions) == list(reps))
    V = proc.traces if shared else np.full(shape, np.nan)
    for k, m in enumerate(shots_meta):
        ri, pi = r_index[int(m.repetition)], p_index[int(m.particle)]
        if filled[ri, pi]:
            raise ValueError(f"{m.source}: particle {m.particle} repetition {m.repetition} is also given by "
                             f"{filled[ri, pi]}")
        filled[ri, pi] = m.source or "<shot>"
        v0 = shot_v0[k]
        if v0 is not None and math.isfinite(v0) and v0 > 0:
            V0[ri, pi] = v0
        s_t, s_v, ok = hertz_scales(v0, v0_nominal) if rescale else (1.0, 1.0, False)
        if rescale and not ok:
            unrescaled.append(m.source)
        n_rescaled += ok
        n_estimated += bool(ok and estimated[k])
        if items is None:
            src = shots[k]
            V[ri, pi] = aligned_trace(src.channels[m.ldv_channel], src.t0, src.sample_interval, 0.0, t,
                                      time_scale=s_t, amplitude_scale=s_v)
            continue
        it = items[k]
        if shared:
            continue
        if (it.rescaled == ok) and (same_target or not ok):
            V[ri, pi] = it.trace                # the trace align.process computed (the cross-check's)
        else:
            src = it.source
            V[ri, pi] = aligned_trace(src.channels[m.ldv_channel], src.t0, src.sample_interval, it.impact_time_s, t,
                                      delay_s=delay, time_scale=s_t, amplitude_scale=s_v)
    if unrescaled:
        warnings.warn(f"stitch: {len(unrescaled)} shot(s) of unknown striker velocity stitched without Hertz "
                      f"rescaling (first: {unrescaled[0]})", UserWarning, stacklevel=2)
    if exp is not None:
        pos, mass, heavy, bb = chain_arrays(exp, particles)
        m0 = float(exp.striker_mass_kg)
        chain = _sim_chain(exp)
        beta_s = exp.striker_beta if chain is not None else None     # the experiment's striker on bead 1
    else:
        pos = np.full(particles.size, np.nan)
        mass = np.full(particles.size, np.nan)
        heavy = np.zeros(particles.size, bool)
        bb, m0, chain, beta_s = None, None, None, None
    # the stitching done, not the one asked for: "rescaled" only when some shot was rescaled
    done = ("rescaled (estimated v0)" if n_estimated else "rescaled") if n_rescaled else "raw"
    prov = {"ldvkit_version": __version__, "stitching": done, "stitching_requested": "rescaled" if rescale else "raw",
            "n_rescaled": int(n_rescaled), "n_v0_estimated": int(n_estimated), "v0_nominal_m_s": v0_nominal, "unrescaled_shots": unrescaled, **base_prov}
    if exp is not None and exp.source:
        prov["experiment"] = str(exp.source)
    if provenance:
        prov.update(provenance)
    return SurfaceMap(t, particles, V, pos, mass, heavy, V0, v0_nominal, m0, bb, done, reps, chain, prov,
                      striker_beta=beta_s)
