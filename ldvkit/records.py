"""The outcome of one shot: :class:`ShotRecord`, with its reason and flag codes.

Every input shot of :func:`ldvkit.align.process` (and every listed file that could not be read)
gets exactly one :class:`ShotRecord`, created once and updated as the shot passes through quality
control.  ``ShotRecord.to_json()`` is its entry in ``summary.json`` ``shots`` (DESIGN.md):
the contract keys ``file, particle, repetition, status, reason, impact_time_s,
striker_velocity_m_s`` and the extras ``method, threshold_time_s, impact_offset_samples,
xcorr_lag_samples, fit_residual_V, flags``, and ``notes`` only when the manifest gave the shot notes.

Control flow tests :attr:`ShotRecord.reason_code` (a :class:`ReasonCode`) and
:attr:`ShotRecord.flag_codes` (:class:`FlagCode`), never the human text.

How :class:`ldvkit.align.Processed` exposes them: ``processed.records`` lists one ShotRecord per
input in input order (the shots of the ShotSet, then its unreadable files);
``processed.items`` holds an :class:`ldvkit.align.AlignedShot` ``(record, source, aligned)`` for
each ok shot, whose ``record`` is the same object as the one in ``processed.records``.

For code written against the former record dicts, a ShotRecord also answers ``record["status"]``,
``record.get("reason")``, ``record.keys()`` / ``items()`` (the JSON keys, read-only).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

__all__ = ["ShotRecord", "ReasonCode", "FlagCode", "STATUSES", "JSON_KEYS", "CONTRACT_KEYS"]

#: Values of :attr:`ShotRecord.status`.
STATUSES = ("ok", "rejected")

#: The DESIGN contract keys of a ``summary.json`` ``shots`` entry, in order.
CONTRACT_KEYS = ("file", "particle", "repetition", "status", "reason", "impact_time_s", "striker_velocity_m_s")

#: Every key of :meth:`ShotRecord.to_json`, in order (the contract keys, then the extras).
JSON_KEYS = CONTRACT_KEYS + ("method", "threshold_time_s", "impact_offset_samples", "xcorr_lag_samples",
                             "fit_residual_V", "flags", "v0_estimated_m_s", "v0_estimated_std_m_s",
                             "trigger_peak_V")


class ReasonCode(str, Enum):
    """Why a shot was rejected (:attr:`ShotRecord.reason_code`); the value is a short human label."""

    NO_NUMBER = "no particle number"            #: no particle/repetition number for the shot
    OUTSIDE_CHAIN = "outside the chain"         #: particle number beyond the chain of experiment.toml
    MISSING_CHANNEL = "missing channel"         #: LDV or trigger channel not in the shot
    NO_IMPACT = "no impact"                     #: no impact found on the trigger channel
    RECORD_EDGE = "record edge"                 #: the trigger (or the needed window) at the record's edge
    SHORT_RECORD = "short record"               #: the record covers much less than the others'
    SATURATED = "saturated"                     #: LDV over range or clipped
    BAD_LDV = "bad LDV signal"                  #: LDV channel with NaN samples or constant
    CONVERSION = "conversion"                   #: no valid decoder scale / beam angle / unit
    DUPLICATE = "duplicate"                     #: another ok shot gives the same (particle, repetition)
    REPETITIONS_DISAGREE = "repetitions disagree"   #: alignment off against the particle's other repetitions
    UNREADABLE = "unreadable"                   #: the file could not be read

    def __str__(self) -> str:
        return self.value


class FlagCode(str, Enum):
    """What a kept (ok) shot is flagged for (:attr:`ShotRecord.flag_codes`)."""

    V0_UNKNOWN = "v0 unknown"                   #: no striker velocity: stitched without Hertz rescaling
    V0_ESTIMATED = "v0 estimated"               #: no striker velocity: estimated from the shot (ldvkit.align.v0)
    POOR_FIT = "poor fit"                       #: Hertz onset fit residual well above the trigger noise
    POSSIBLE_CLIPPING = "possible clipping"     #: flat top within the noise of the pulse shape
    TWO_DISAGREE = "two repetitions disagree"   #: only two repetitions, and they disagree
    NO_SIGNAL = "no signal to cross-check"      #: the particle's traces hold no signal above the noise
    SHORT_RECORD = "short record"               #: the record is shorter than most and shortens the window
    AT_REST = "at rest"                         #: constant LDV: no motion recorded (not reached, or signal lost)

    def __str__(self) -> str:
        return self.value


def _num(x):
    if x is None:
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _int(x):
    if x is None:
        return None
    try:
        return int(x)
    except (TypeError, ValueError):
        return None


@dataclass
class ShotRecord:
    """What happened to one input shot (or unreadable file).

    Attributes
    ----------
    file : str or None
        The shot's source (as named in the manifest, or the relative path).
    particle, repetition : int or None
        1-based; None when unknown.
    status : {"ok", "rejected"}
    reason : str or None
        Human text saying why it was rejected (None when ok).
    reason_code : ReasonCode or None
        The same, as a code (None when ok).
    impact_time_s : float or None, s
        Impact moment on the file's own time axis.
    striker_velocity_m_s : float or None, m/s
        The shot's impact velocity (None when unknown).
    method : str or None
        Impact-detection method (``"hertz"`` or ``"threshold"``).
    threshold_time_s : float or None, s
        The plain trigger instant (threshold crossing) on the own axis.
    impact_offset_samples : float or None, samples
        Threshold instant minus impact moment (:attr:`ldvkit.align.ImpactEstimate.impact_offset_samples`).
    xcorr_lag_samples : float or None, samples
        Lag against the particle's other repetitions (None when not checked).
    fit_residual_V : float or None, V
        RMS residual of the Hertz onset fit (:attr:`ldvkit.align.ImpactEstimate.fit_residual_V`).
    flags : list of str
        Human notes on a kept shot.
    flag_codes : list of FlagCode
        One code per entry of `flags` (same order).
    v0_estimated_m_s, v0_estimated_std_m_s : float or None, m/s
        Impact velocity estimated from the shot itself when `striker_velocity_m_s` is unknown
        (:func:`ldvkit.align.v0.estimate_v0`), and its standard uncertainty.
    trigger_peak_V : float or None, V
        Height of the trigger (sensor-bead force) pulse above its baseline, polarity applied.
    trigger_peak_std_V : float or None, V
        Standard uncertainty of `trigger_peak_V` from the trigger noise (not in JSON).
    ldv_peak_m_s, ldv_peak_time_s : float or None
        Largest LDV speed (m/s, converted) after the impact, and the span after the impact it was taken
        over (s); not in JSON.
    opposite_peak_V : float or None, V
        When no impact was found: the height of the trigger pulse of the opposite polarity, if it stands
        clear of the noise (a wrong ``[trigger] polarity``; not in JSON).
    notes : str or None
        The manifest's ``notes`` for the shot (``ShotMeta.notes``); in :meth:`to_json` only when set.
    """

    file: str | None
    particle: int | None = None
    repetition: int | None = None
    status: str = "ok"
    reason: str | None = None
    reason_code: ReasonCode | None = None
    impact_time_s: float | None = None
    striker_velocity_m_s: float | None = None
    method: str | None = None
    threshold_time_s: float | None = None
    impact_offset_samples: float | None = None
    xcorr_lag_samples: float | None = None
    fit_residual_V: float | None = None
    flags: list = field(default_factory=list)
    flag_codes: list = field(default_factory=list)
    v0_estimated_m_s: float | None = None
    v0_estimated_std_m_s: float | None = None
    trigger_peak_V: float | None = None
    trigger_peak_std_V: float | None = None
    ldv_peak_m_s: float | None = None
    ldv_peak_time_s: float | None = None
    opposite_peak_V: float | None = None
    notes: str | None = None

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"record for {self.file!r} has status {self.status!r}; expected 'ok' or 'rejected'")
        if self.reason_code is not None:
            self.reason_code = ReasonCode(self.reason_code)

    # ---- outcome ----------------------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        """True when the shot was kept."""
        return self.status == "ok"

    def reject(self, code: ReasonCode, reason: str) -> "ShotRecord":
        """Mark the shot rejected with a code and its human reason; returns ``self``."""
        self.status = "rejected"
        self.reason_code = ReasonCode(code)
        self.reason = str(reason)
        return self

    def flag(self, code: FlagCode, text: str | None = None) -> "ShotRecord":
        """Add a flag (kept shot); `text` defaults to the code's label.  Returns ``self``."""
        code = FlagCode(code)
        self.flags.append(str(text) if text is not None else code.value)
        self.flag_codes.append(code)
        return self

    @property
    def v0_m_s(self) -> float | None:
        """The impact velocity the shot is rescaled with: the stated one, else the estimate (None: neither)."""
        return self.striker_velocity_m_s if self.striker_velocity_m_s is not None else self.v0_estimated_m_s

    def has_flag(self, code: FlagCode) -> bool:
        """True when the record carries a flag of this code."""
        return FlagCode(code) in self.flag_codes

    # ---- JSON ---------------------------------------------------------------------------------------
    def to_json(self) -> dict:
        """The ``summary.json`` ``shots`` entry: :data:`JSON_KEYS` (and ``notes`` when set), JSON-clean
        (NaN -> None).

        Examples
        --------
        >>> r = ShotRecord("p01_r1.csv", 1, 1, impact_time_s=1e-4, striker_velocity_m_s=0.94)
        >>> r.reject(ReasonCode.SATURATED, "saturated LDV: 3 samples over range").to_json()["reason"]
        'saturated LDV: 3 samples over range'
        >>> list(r.to_json())[:7] == list(CONTRACT_KEYS)
        True
        """
        ok = self.status == "ok"
        out = {"file": None if self.file is None else str(self.file),
                "particle": _int(self.particle), "repetition": _int(self.repetition), "status": self.status,
                "reason": None if ok else str(self.reason or "rejected (no reason given)"),
                "impact_time_s": _num(self.impact_time_s),
                "striker_velocity_m_s": _num(self.striker_velocity_m_s),
                "method": None if self.method is None else str(self.method),
                "threshold_time_s": _num(self.threshold_time_s),
                "impact_offset_samples": _num(self.impact_offset_samples),
                "xcorr_lag_samples": _num(self.xcorr_lag_samples),
                "fit_residual_V": _num(self.fit_residual_V),
                "flags": [str(f) for f in self.flags],
                "v0_estimated_m_s": _num(self.v0_estimated_m_s),
                "v0_estimated_std_m_s": _num(self.v0_estimated_std_m_s),
                "trigger_peak_V": _num(self.trigger_peak_V)}
        if self.notes:
            out["notes"] = str(self.notes)
        return out

    # ---- read-only mapping view (the former record dicts) ---------------------------------------------
    def keys(self):
        """The JSON keys (:data:`JSON_KEYS`)."""
        return list(JSON_KEYS)

    def items(self):
        """(key, value) pairs of the JSON keys, values as stored (not JSON-cleaned)."""
        return [(k, getattr(self, k)) for k in JSON_KEYS]

    def __getitem__(self, key):
        if key not in JSON_KEYS and key not in ("reason_code", "flag_codes"):
            raise KeyError(key)
        return getattr(self, key)

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key) -> bool:
        return key in JSON_KEYS

    def __iter__(self):
        return iter(JSON_KEYS)
