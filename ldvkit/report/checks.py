"""Physics checks of a report: what the measurement must satisfy whatever mistake was made.

Every report runs :func:`run_checks`. The checks follow from the physics, not from a list of known
mistakes, so that a unit or wiring error of any kind shows in at least one of them: the pulse cannot
hold more energy than the striker brought; bead 1 moves like the striker (its peak velocity is what the
simulation of the chain at the shot's v0 gives); the pulse travels at the chain's speed; a stated v0 is
what the trigger (sensor-bead force ~ v0^(6/5)) implies; the arrival times line up with the chain's
beads. Each finding is a :class:`Check`, written to summary.json ``checks`` as
``{"code", "severity", "message", "keys", "shots"}`` (DESIGN.md lists the codes):

``energy_exceeds_input`` (error)
    E/E0 above ``1 + max(energy_excess, 3 standard errors)`` at some time.
``first_bead_velocity`` (error)
    The first measured bead's leading peak over the simulation's, outside
    ``first_bead_ratio_min..first_bead_ratio_max`` (scale, angle, v0 units).
``speed_vs_model`` (error)
    The fitted pulse speed off the simulation's by more than ``speed_tolerance``; without a simulation,
    off Nesterenko's law for the heavy beads by a ratio outside ``speed_law_ratio_min..max``.
``v0_implausible`` (error)
    A stated v0 more than ``v0_factor`` from the nominal, or from the v0 its trigger peak implies
    against the other shots; a nominal beyond the elastic Hertz regime.
``particle_offset`` (error)
    The measured arrival times fit the simulated ones best with a shift of whole beads.
``trigger_polarity`` (error), ``channels_swapped`` (error), ``unused_table`` (warning),
``duplicate_content`` (warning), ``most_rejected`` (error)
    See :func:`run_checks`.

A check needs what it compares: without a simulation the model checks are skipped or fall back as
said; with fewer than three measured particles the speed and offset checks are skipped. Thresholds
are :data:`ldvkit.defaults.CHECKS`, overridden by experiment.toml ``[checks]``.
"""
from __future__ import annotations

import difflib
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

import sim

from .. import defaults as _d
from ..analysis import nesterenko_speed
from ..experiment import _SCHEMA, FOREIGN_TABLES
from ..records import ReasonCode

__all__ = ["Check", "CODES", "SEVERITIES", "run_checks", "thresholds"]

#: Every check code, with its severity.
CODES = {"energy_exceeds_input": "error", "first_bead_velocity": "error", "speed_vs_model": "error",
         "v0_implausible": "error", "particle_offset": "error", "trigger_polarity": "error",
         "channels_swapped": "error", "unused_table": "warning", "duplicate_content": "warning",
         "most_rejected": "error"}
#: Severities, most severe first.
SEVERITIES = ("error", "warning", "note")

#: The keys of experiment.toml (and manifest columns) a scale problem points at.
_SCALE_KEYS = ["ldv.scale_m_s_per_V", "ldv.angle_deg", "striker.velocity_m_s", "shots.csv:striker_velocity_m_s"]
#: A nominal v0 whose Hertz peak pressure exceeds this is beyond any steel's elastic limit, Pa.
_MAX_PRESSURE_PA = 10e9


@dataclass
class Check:
    """One finding of the physics checks (an entry of summary.json ``checks``)."""
    code: str
    severity: str
    message: str
    keys: list = field(default_factory=list)
    shots: int = 0

    def to_json(self) -> dict:
        return {"code": self.code, "severity": self.severity, "message": self.message, "keys": list(self.keys),
                "shots": int(self.shots)}


def thresholds(experiment) -> dict:
    """:data:`ldvkit.defaults.CHECKS` with experiment.toml's ``[checks]`` over it."""
    out = dict(_d.CHECKS)
    if experiment is not None:
        out.update(getattr(experiment, "checks", {}) or {})
    return out


def _finite(a):
    a = np.asarray(a, dtype=float)
    return a[np.isfinite(a)]


def _first_bead(meas, model, th, exp, n_ok):
    lp, mp = meas.leading_pulse, model.leading_pulse
    pm, vm = np.asarray(lp["particle"]), np.asarray(lp["peak_velocity_m_s"], float)
    ps, vs = np.asarray(mp["particle"]), np.asarray(mp["peak_velocity_m_s"], float)
    good = np.isfinite(vm) & (vm > 0)
    if not good.any():
        return []
    p = int(pm[good][0])
    j = np.flatnonzero(ps == p)
    if j.size == 0 or not (np.isfinite(vs[j[0]]) and vs[j[0]] > 0):
        return []
    v_meas, v_sim = float(vm[good][0]), float(vs[j[0]])
    ratio = v_meas / v_sim
    if th["first_bead_ratio_min"] <= ratio <= th["first_bead_ratio_max"]:
        return []
    scale = exp.ldv.scale_m_s_per_V if exp is not None else float("nan")
    angle = exp.ldv.angle_deg if exp is not None else float("nan")
    return [Check("first_bead_velocity", "error",
                  f"bead {p}'s leading peak is {v_meas:.4g} m/s where the simulation of this chain at the shot's v0 "
                  f"gives {v_sim:.4g} m/s (ratio {ratio:.3g}, expected {th['first_bead_ratio_min']:g}.."
                  f"{th['first_bead_ratio_max']:g}): check [ldv] scale_m_s_per_V ({scale:g} (m/s)/V), "
                  f"[ldv] angle_deg ({angle:g} degrees, not radians) and the striker velocity units",
                  list(_SCALE_KEYS), n_ok)]


def _energy(meas, th, exp, n_ok):
    en = meas.energy
    mean, std, n = (np.asarray(en[k], dtype=float) for k in ("mean", "std", "n"))
    with np.errstate(all="ignore"):
        sem = np.where(n >= 2, std / np.sqrt(n), 0.0)
        excess = mean - 1.0 - np.maximum(th["energy_excess"], 3.0 * np.nan_to_num(sem))
    if not np.any(excess > 0):
        return []
    i = int(np.nanargmax(mean))
    t = np.asarray(en["t_s"], dtype=float)[i]
    scale = exp.ldv.scale_m_s_per_V if exp is not None else float("nan")
    return [Check("energy_exceeds_input", "error",
                  f"E/E0 reaches {mean[i]:.3g} at {t * 1e3:.3g} ms, more than the striker brought (1): check [ldv] "
                  f"scale_m_s_per_V ({scale:g} (m/s)/V) and the striker velocity units", list(_SCALE_KEYS), n_ok)]


def _speed(meas, model, th, exp, n_ok):
    v = meas.pulse_speed_m_s
    if not (math.isfinite(v) and v > 0):
        return []
    keys = ["chain.heavy_diameter_mm", "chain.light_diameter_mm", "chain.diameters_mm", "striker.velocity_m_s",
            "shots.csv:striker_velocity_m_s", "sample_rate_hz"]
    if model is not None and math.isfinite(model.pulse_speed_m_s) and model.pulse_speed_m_s > 0:
        ref, what = model.pulse_speed_m_s, "the simulation of this chain"
        ratio = v / ref
        bad = abs(ratio - 1.0) > th["speed_tolerance"]
        allowed = f"+-{100 * th['speed_tolerance']:g} %"
    elif exp is not None:
        ref = _nesterenko(exp)
        if ref is None:
            return []
        what = "Nesterenko's law for a chain of the heavy beads"
        ratio = v / ref
        bad = not th["speed_law_ratio_min"] <= ratio <= th["speed_law_ratio_max"]
        allowed = f"a ratio {th['speed_law_ratio_min']:g}..{th['speed_law_ratio_max']:g}"
    else:
        return []
    if not bad:
        return []
    d = exp.chain.diameters_mm[0] if exp is not None else float("nan")
    return [Check("speed_vs_model", "error",
                  f"the pulse travels at {v:.4g} m/s where {what} gives {ref:.4g} m/s (ratio {ratio:.3g}, allowed "
                  f"{allowed}): check the bead diameters in [chain] (mm; the first is {d:g} mm), the striker "
                  f"velocity units and the files' sample interval", keys, n_ok)]


def _nesterenko(exp):
    """Nesterenko's speed (m/s) in a chain of the first (heavy) bead at the striker's Hertz peak force."""
    try:
        mat = sim.Material(exp.chain.E_Pa, exp.chain.nu, exp.chain.rho_kg_m3)
        r1 = 0.5e-3 * float(exp.chain.diameters_mm[0])
        rs = exp.striker.radius_m
        beta = float(sim.hertz_beta(mat, rs, r1))
    except (ValueError, TypeError, AttributeError):
        return None
    m1 = 4.0 / 3.0 * math.pi * r1 ** 3 * exp.chain.rho_kg_m3
    ms = exp.striker_mass_kg
    mstar = ms * m1 / (ms + m1)
    v0 = exp.striker.velocity_m_s
    dm = (5.0 * mstar * v0 ** 2 / (4.0 * beta)) ** 0.4
    return float(nesterenko_speed(beta * dm ** 1.5, 2.0 * r1, mat))


def _hertz_pressure(exp):
    """Peak Hertz contact pressure (Pa) of the striker on bead 1 at the nominal v0, or None."""
    try:
        E, nu, rho = exp.chain.E_Pa, exp.chain.nu, exp.chain.rho_kg_m3
        r1, rs = 0.5e-3 * float(exp.chain.diameters_mm[0]), exp.striker.radius_m
    except (AttributeError, IndexError, TypeError):
        return None
    R = r1 * rs / (r1 + rs)
    Es = E / (2.0 * (1.0 - nu * nu))
    m1 = 4.0 / 3.0 * math.pi * r1 ** 3 * rho
    ms = exp.striker_mass_kg
    mstar = ms * m1 / (ms + m1)
    beta = 4.0 / 3.0 * Es * math.sqrt(R)
    dm = (5.0 * mstar * exp.striker.velocity_m_s ** 2 / (4.0 * beta)) ** 0.4
    a = math.sqrt(R * dm)
    return 3.0 * beta * dm ** 1.5 / (2.0 * math.pi * a * a)


def _v0(records, th, exp, v0_nominal):
    out = []
    f = th["v0_factor"]
    if exp is not None:
        p = _hertz_pressure(exp)
        v = exp.striker.velocity_m_s
        if p is not None and p > _MAX_PRESSURE_PA:
            out.append(Check("v0_implausible", "error",
                             f"the nominal striker velocity {v:g} m/s would press the beads at {p / 1e9:.3g} GPa, far "
                             f"beyond the elastic limit of steel (0.94 m/s gives ~4.5 GPa): check [striker] "
                             f"velocity_m_s (m/s, not mm/s)", ["striker.velocity_m_s"], 0))
    stated = [r for r in records if r.striker_velocity_m_s is not None and r.striker_velocity_m_s > 0]
    if v0_nominal and stated:
        off = [r for r in stated if not 1.0 / f <= r.striker_velocity_m_s / v0_nominal <= f]
        if off:
            vals = _finite([r.striker_velocity_m_s for r in off])
            out.append(Check("v0_implausible", "error",
                             f"{len(off)} shot(s) state a striker velocity {np.min(vals):.4g}..{np.max(vals):.4g} m/s, "
                             f"more than {f:g}x from the nominal {v0_nominal:g} m/s: check the manifest's "
                             f"striker_velocity_m_s column (m/s) and [striker] velocity_m_s",
                             ["shots.csv:striker_velocity_m_s", "striker.velocity_m_s"], len(off)))
    # against the trigger: P = g v0^(6/5) with one gain g for the folder
    pk = [r for r in stated if r.ok and r.trigger_peak_V]
    if len(pk) >= 3:
        g = np.array([math.log(r.trigger_peak_V) - 1.2 * math.log(r.striker_velocity_m_s) for r in pk])
        dev = (g - np.median(g)) / 1.2                  # ln(v0 stated / v0 implied by the trigger)
        off = np.abs(dev) > math.log(f)
        if off.any():
            out.append(Check("v0_implausible", "error",
                             f"{int(off.sum())} shot(s) state a striker velocity more than {f:g}x from what their "
                             f"trigger peak implies against the other shots (force ~ v0^(6/5)): check the manifest's "
                             f"striker_velocity_m_s column (units, rows)", ["shots.csv:striker_velocity_m_s"],
                             int(off.sum())))
    return out


def _offset(meas, model_track, th):
    lp = meas.leading_pulse
    pm, tm = np.asarray(lp["particle"], int), np.asarray(lp["arrival_s"], float)
    good = np.isfinite(tm)
    if model_track is None or good.sum() < 4:
        return []
    pm, tm = pm[good], tm[good]
    ps, ts = model_track
    sim_t = dict(zip(ps.tolist(), ts.tolist()))

    def misfit(k):
        pairs = [(a, sim_t.get(int(p) + k)) for p, a in zip(pm, tm)]
        pairs = [(a, b) for a, b in pairs if b is not None and math.isfinite(b)]
        if len(pairs) < max(4, int(0.6 * pm.size)):
            return math.inf
        a, b = np.array(pairs).T
        scale = float(a @ b / (b @ b))                 # a free time scale: a v0 error is not a shift
        return float(np.median(np.abs(a - scale * b)))

    res = {k: misfit(k) for k in range(-3, 4)}
    best = min(res, key=res.get)
    spacing = float(np.median(np.diff(np.sort(_finite(ts))))) if ts.size > 2 else math.inf
    if best == 0 or not math.isfinite(res[best]):
        return []
    if not (res[best] < th["offset_improvement"] * res[0] and res[0] > 0.25 * spacing):
        return []
    return [Check("particle_offset", "error",
                  f"the measured arrival times match the simulated ones best with the particle numbers shifted by "
                  f"{best:+d} (median misfit {res[best] * 1e6:.3g} us against {res[0] * 1e6:.3g} us unshifted): check "
                  f"the manifest's particle column (a row offset, or counting from 0)", ["shots.csv:particle"],
                  int(pm.size))]


def _polarity(records, exp):
    noimp = [r for r in records if r.reason_code in (ReasonCode.NO_IMPACT, ReasonCode.RECORD_EDGE)]
    flipped = [r for r in noimp if r.opposite_peak_V]
    if not flipped or len(flipped) < 0.5 * len(noimp):
        return []
    pol = exp.trigger.polarity if exp is not None else 1
    peak = float(np.median([r.opposite_peak_V for r in flipped]))
    return [Check("trigger_polarity", "error",
                  f"{len(flipped)} shot(s) find no impact (or one at the record's edge), and their trigger swings the other way, to "
                  f"{-pol * peak:+.3g} V: set [trigger] polarity = {-pol} (or check the piezo leads)",
                  ["trigger.polarity"], len(flipped))]


def _swapped(records, exp, dt):
    """The trigger channel's pulse arrives later the further the particle: it is an LDV trace."""
    pts = [(r.particle, r.threshold_time_s) for r in records if r.particle is not None and r.threshold_time_s is not None]
    if len(pts) < 5:
        return []
    p, t = np.array(pts, dtype=float).T
    if np.unique(p).size < 4:
        return []
    meds = {q: float(np.median(t[p == q])) for q in np.unique(p)}
    q = np.array(sorted(meds))
    tq = np.array([meds[k] for k in q])
    span = float(np.ptp(tq))
    if not span > 20.0 * dt:
        return []
    r = float(np.corrcoef(q, tq)[0, 1])
    if not r > 0.9:
        return []
    ldv = exp.ldv.channel if exp is not None else "?"
    trig = exp.trigger.channel if exp is not None else "?"
    slope = float(np.polyfit(q, tq, 1)[0])
    return [Check("channels_swapped", "error",
                  f"the trigger channel {trig!r} rises {slope * 1e6:.3g} us later per particle (over "
                  f"{int(q[0])}..{int(q[-1])}): it records the travelling pulse, not the sensor bead; are [ldv] "
                  f"channel {ldv!r} and [trigger] channel {trig!r} swapped?", ["ldv.channel", "trigger.channel"],
                  len(pts))]


def _unused(exp):
    if exp is None:
        return []
    out = []
    for name in exp.extra:
        if name in FOREIGN_TABLES:
            continue
        near = difflib.get_close_matches(name, list(_SCHEMA) + list(FOREIGN_TABLES), n=1, cutoff=0.6)
        hint = f"; did you mean [{near[0]}]?" if near else f"; ldvkit reads {', '.join(f'[{s}]' for s in _SCHEMA)}"
        out.append(Check("unused_table", "warning",
                         f"experiment.toml table [{name}] is not used by ldvkit{hint} (its values were ignored, the "
                         f"defaults used)", [name], 0))
    return out


def _duplicates(shotset):
    dups = getattr(shotset, "duplicate_files", None)
    dups = list(dups() if callable(dups) else dups or [])
    if not dups:
        return []
    kept, dropped = dups[0]
    more = f" and {len(dups) - 1} more pair(s)" if len(dups) > 1 else ""
    return [Check("duplicate_content", "warning",
                  f"{len(dups)} file(s) hold the same samples as another: {dropped} is a copy of {kept}{more}; each "
                  f"recording was used once", ["shots.csv:file"], len(dups))]


def _most_rejected(records, th):
    n = len(records)
    ok = sum(r.ok for r in records)
    if n == 0 or ok >= th["min_ok"] * n:
        return []
    reasons = Counter(str(r.reason_code) for r in records if not r.ok)
    top, count = reasons.most_common(1)[0]
    return [Check("most_rejected", "error",
                  f"only {ok} of {n} shots are ok (fewer than {100 * th['min_ok']:g} %); the commonest reason: {top} "
                  f"({count} shots)", [], n - ok)]


def run_checks(*, experiment, shotset, records, meas, model=None, model_track=None, v0_nominal=None,
               sample_interval=None, min_ok=None) -> list[Check]:
    """Every physics check on one report.

    Parameters
    ----------
    experiment : Experiment or None
    shotset : ShotSet
        What was read (``duplicate_files``: (kept, dropped) pairs of files with identical samples).
    records : list of ShotRecord
        One per input shot (:attr:`ldvkit.align.Processed.records`).
    meas : ldvkit.report.quantities.Quantities
        The measured map's analysis.
    model : Quantities, optional
        The simulation of the chain at the nominal v0, analysed on the measured particles.
    model_track : (particles, arrival_s), optional
        The simulation's leading-pulse arrival at every bead of the chain (for ``particle_offset``).
    v0_nominal : float, optional, m/s
    sample_interval : float, optional, s
        The records' sample interval.
    min_ok : float, optional
        Fraction of ok shots below which ``most_rejected`` is an error (default ``[checks] min_ok``).

    Returns
    -------
    list of Check
        Errors first, then warnings, then notes.
    """
    th = thresholds(experiment)
    if min_ok is not None:
        th["min_ok"] = float(min_ok)
    n_ok = sum(r.ok for r in records)
    out = []
    if meas is not None:
        out += _energy(meas, th, experiment, n_ok)
        if model is not None:
            out += _first_bead(meas, model, th, experiment, n_ok)
        out += _speed(meas, model, th, experiment, n_ok)
        out += _offset(meas, model_track, th)
    out += _v0(records, th, experiment, v0_nominal)
    out += _polarity(records, experiment)
    out += _swapped(records, experiment, sample_interval or 0.0)
    out += _unused(experiment)
    out += _duplicates(shotset)
    out += _most_rejected(records, th)
    return sorted(out, key=lambda c: SEVERITIES.index(c.severity))
