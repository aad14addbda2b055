"""Impact velocity of shots whose striker velocity was not measured, estimated from the shots themselves.

An undamped Hertzian chain is exactly self-similar in the impact velocity (DESIGN.md): velocities
scale as ``v0``, times as ``v0^(-1/5)`` and contact forces as ``v0^(6/5)``.  The trigger channel is
the sensor bead's force (the mean of its two contact forces), recorded by the same sensor and the
same amplifier on every shot, so the height of its pulse is ``P = g v0^(6/5)`` with one gain ``g``
for the whole folder: ``v0 = (P / g)^(5/6)``.  The relative velocities of all shots follow from their
trigger peaks alone; the gain (the absolute scale) is fixed by

* the shots whose striker velocity is known (the manifest's column), when there are at least
  :data:`MIN_ANCHORS` of them: ``g`` is the median of ``P / v0^(6/5)`` over those shots; else
* the nominal velocity (``[striker] velocity_m_s``): the shots fall into velocity groups (a gap of
  more than :data:`GROUP_GAP` in ``ln v0`` between neighbours separates groups), and the geometric
  mean of one group is set to the nominal: with one group, that group; with several, the group the
  LDV traces say was struck at the nominal (each shot's largest LDV speed against the model's for its
  particle at the nominal v0, when a ``reference`` is given: the group whose LDV-implied v0 is nearest
  the nominal), else the largest group (ties: the slower).  The LDV traces only choose the group:
  they depend on the decoder scale, the angle and losses, the trigger's ratios do not.

The estimate's standard uncertainty combines the trigger noise on the peak (propagated with the
exponent 5/6) with the anchor's uncertainty (the scatter of ``ln v0`` over the anchoring shots over
the square root of their number).  :func:`trigger_peak` measures the peak: a least-squares parabola
through the :data:`PEAK_HALF_WIDTH` samples each side of the largest sample (not the largest sample
itself, which is biased by the noise, the quantization and the sampling phase); a clipped trigger
(the pipeline's flat-top test, as for the LDV) gives no peak, and that shot keeps an unknown v0.
"""
from __future__ import annotations

import math

import numpy as np

from ..records import FlagCode

__all__ = ["trigger_peak", "estimate_v0", "V0Estimate", "MIN_ANCHORS", "GROUP_GAP", "PEAK_HALF_WIDTH"]

#: Shots of known v0 needed to anchor the trigger gain on them (else the nominal anchors it).
MIN_ANCHORS = 3
#: A gap in ln(v0) between neighbouring estimates that separates two velocity groups (~16 %).
GROUP_GAP = 0.15
#: Samples each side of the trigger's largest sample in the peak parabola.
PEAK_HALF_WIDTH = 3


def trigger_peak(y, baseline, noise=None, *, clipped=False):
    """Height of a trigger pulse above its baseline and its standard uncertainty.

    Parameters
    ----------
    y : ndarray, V
        The trigger channel with the polarity applied (compression positive).
    baseline : float, V
        Its level before the impact.
    noise : float, optional, V
        Noise sigma of one sample (default: no uncertainty, NaN).
    clipped : bool
        The caller found the pulse's top clipped (then there is no peak).

    Returns
    -------
    height, std : float or None, V
        None when the pulse is `clipped` or its maximum lies at the record's edge.

    Examples
    --------
    >>> t = np.arange(200) * 1e-6
    >>> y = 4.0 * np.exp(-0.5 * ((t - 100.3e-6) / 20e-6) ** 2)
    >>> round(trigger_peak(y, 0.0)[0], 4)
    4.0
    """
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(y)
    if clipped or not finite.all() or y.size < 2 * PEAK_HALF_WIDTH + 1:
        return None, None
    k = int(np.argmax(y))
    top = y[k]
    lo, hi = k - PEAK_HALF_WIDTH, k + PEAK_HALF_WIDTH + 1
    if lo < 0 or hi > y.size:
        return None, None
    x = np.arange(lo, hi) - k
    c = np.polyfit(x, y[lo:hi], 2)
    if c[0] < 0:
        xv = -c[1] / (2 * c[0])
        peak = float(np.polyval(c, xv)) if abs(xv) <= 1.0 else float(top)
    else:
        peak = float(top)
    height = peak - float(baseline)
    if not height > 0:
        return None, None
    # the vertex of a least-squares parabola over n samples: about sigma / sqrt(n / 2)
    std = float(noise) / math.sqrt((hi - lo) / 2.0) if noise is not None and math.isfinite(noise) else float("nan")
    return height, std


class V0Estimate:
    """What :func:`estimate_v0` did, for the report.

    Attributes
    ----------
    n_estimated : int
        Shots given an estimate.
    n_unusable : int
        Shots of unknown v0 whose trigger gives no peak (clipped, ...): left unknown.
    anchor : str
        ``"known v0"`` or ``"nominal"`` (or ``""`` when nothing was estimated).
    groups : list of dict
        ``{"v0_m_s", "n"}`` per velocity group found (geometric mean of its estimates).
    rule : str
        One sentence for the page.
    """

    def __init__(self):
        self.n_estimated = 0
        self.n_unusable = 0
        self.anchor = ""
        self.groups = []
        self.rule = ""

    def to_json(self) -> dict:
        return {"n_estimated": self.n_estimated, "n_unusable": self.n_unusable, "anchor": self.anchor,
                "groups": list(self.groups), "rule": self.rule}


def _groups(x):
    """Indices of `x` split into groups at gaps larger than GROUP_GAP (x sorted inside)."""
    order = np.argsort(x)
    xs = x[order]
    cuts = np.flatnonzero(np.diff(xs) > GROUP_GAP) + 1
    return [order[a:b] for a, b in zip(np.r_[0, cuts], np.r_[cuts, xs.size])]


def _ldv_implied(todo, x, v0_nominal, reference):
    """ln v0 - x per shot from its LDV peak against the model's (NaN where not known)."""
    out = np.full(len(todo), np.nan)
    for i, r in enumerate(todo):
        if r.ldv_peak_m_s is None or r.ldv_peak_time_s is None or r.particle is None:
            continue
        ref = reference(int(r.particle), float(r.ldv_peak_time_s))
        if ref is not None and ref > 0 and r.ldv_peak_m_s > 0:
            out[i] = math.log(v0_nominal * r.ldv_peak_m_s / ref) - x[i]
    return out


def estimate_v0(records, v0_nominal, reference=None) -> V0Estimate:
    """Estimate the impact velocity of every ok record whose striker velocity is unknown.

    Sets ``v0_estimated_m_s`` and ``v0_estimated_std_m_s`` on those records and replaces their
    ``v0 unknown`` flag by ``v0 estimated`` (the rule is in the module docstring).  Records of known v0
    are not changed.

    Parameters
    ----------
    records : list of ShotRecord
        The ok shots' records, with ``trigger_peak_V`` and ``trigger_peak_std_V`` measured.
    v0_nominal : float or None, m/s
        The nominal velocity (anchors the scale when fewer than :data:`MIN_ANCHORS` shots have a known v0).
    reference : callable, optional
        ``reference(particle, t_max)`` -> the model's peak speed (m/s) at the nominal v0 (see
        :func:`ldvkit.align.process`): picks the anchored group when there are several.

    Returns
    -------
    V0Estimate
    """
    out = V0Estimate()
    unknown = [r for r in records if r.ok and r.striker_velocity_m_s is None]
    if not unknown:
        return out
    with_peak = [r for r in records if r.ok and r.trigger_peak_V is not None and r.trigger_peak_V > 0]
    known = [r for r in with_peak if r.striker_velocity_m_s is not None]
    todo = [r for r in unknown if r.trigger_peak_V is not None and r.trigger_peak_V > 0]
    out.n_unusable = len(unknown) - len(todo)
    if not todo:
        return out
    # x = ln v0 + ln g^(-5/6): the shot's ln v0 up to one constant
    def x_of(r):
        return (5.0 / 6.0) * math.log(r.trigger_peak_V)

    if len(known) >= MIN_ANCHORS:
        offs = np.array([math.log(r.striker_velocity_m_s) - x_of(r) for r in known])
        shift = float(np.median(offs))
        spread = float(1.4826 * np.median(np.abs(offs - shift))) if offs.size > 1 else 0.0
        anchor_var = spread ** 2 / offs.size
        out.anchor = "known v0"
        out.rule = (f"v0 of {len(todo)} shot(s) estimated from the trigger peak (force ~ v0^(6/5)), its gain "
                    f"calibrated on the {len(known)} shots of known v0")
        xs = np.array([x_of(r) for r in todo]) + shift
        groups = _groups(xs)
    else:
        if v0_nominal is None or not (math.isfinite(v0_nominal) and v0_nominal > 0):
            out.n_unusable = len(unknown)
            return out
        x = np.array([x_of(r) for r in todo])
        groups = _groups(x)
        ref = None
        how = "the largest of"
        if len(groups) > 1 and reference is not None:
            c = _ldv_implied(todo, x, v0_nominal, reference)
            if np.isfinite(c).sum() >= 3:
                c0 = float(np.nanmedian(c))
                ref = min(groups, key=lambda g: abs(float(np.mean(x[g])) + c0 - math.log(v0_nominal)))
                how = "the one the LDV traces place at the nominal, of"
        if ref is None:
            big = max(len(g) for g in groups)
            ref = [g for g in groups if len(g) == big][0]          # (sorted by velocity: ties go to the slower)
        shift = math.log(v0_nominal) - float(np.mean(x[ref]))
        spread = float(np.std(x[ref], ddof=1)) if len(ref) > 1 else 0.0
        anchor_var = spread ** 2 / len(ref)
        out.anchor = "nominal"
        out.rule = (f"v0 of {len(todo)} shot(s) estimated from the trigger peak (force ~ v0^(6/5)); the scale is "
                    f"anchored on the nominal {v0_nominal:g} m/s as the mean of "
                    + ("the shots" if len(groups) == 1 else f"{how} {len(groups)} velocity groups")
                    + " (no shot of known v0)")
        xs = x + shift
    for r, xi in zip(todo, xs):
        v = math.exp(float(xi))
        rel = (5.0 / 6.0) * (r.trigger_peak_std_V / r.trigger_peak_V
                             if r.trigger_peak_std_V is not None and math.isfinite(r.trigger_peak_std_V) else 0.0)
        r.v0_estimated_m_s = v
        r.v0_estimated_std_m_s = v * math.sqrt(rel ** 2 + anchor_var)
        codes = list(r.flag_codes)
        if FlagCode.V0_UNKNOWN in codes:
            i = codes.index(FlagCode.V0_UNKNOWN)
            del r.flags[i], r.flag_codes[i]
        r.flag(FlagCode.V0_ESTIMATED, f"v0 estimated from the trigger peak: {v:.4g} +- "
                                      f"{r.v0_estimated_std_m_s:.2g} m/s")
    out.n_estimated = len(todo)
    out.groups = [{"v0_m_s": float(math.exp(np.mean(xs[g]))), "n": int(len(g))} for g in groups]
    return out
