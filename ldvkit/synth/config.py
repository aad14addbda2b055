"""Configuration of the synthetic acquisition (:class:`SynthConfig`), the generated run
(:class:`SynthRun`) and the building blocks of the acquisition chain: the ADC (:func:`quantize`)
and the decoder low-pass (:func:`decoder_sos`, :func:`decoder_delay`).

The defaults shared with experiment.toml (v0 and its scatter, LDV angle and scale) come from
:mod:`ldvkit.defaults`; the others are written here once, and the ``ldvkit synth`` command reads
them from :class:`SynthConfig`.
"""
from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import defaults as _d
from ..experiment import Experiment
from ..shot import ShotSet

__all__ = ["SynthConfig", "SynthRun", "quantize", "decoder_sos", "decoder_delay", "TRUTH_FILE", "TRUTH_VERSION",
           "FORMATS"]

#: Name of the truth file written beside the shots.
TRUTH_FILE = "truth.json"
#: Version of the truth.json schema (key ``ldvkit_synth_truth``).
TRUTH_VERSION = 1
#: Output formats of :func:`write_folder`.
FORMATS = ("native", "keysight", "tektronix", "tektronix-tds", "picoscope", "keysight-bin", "uff58")


@dataclass(frozen=True)
class SynthConfig:
    """Parameters of the synthetic acquisition (defaults: DESIGN.md's table).

    Parameters
    ----------
    v0_m_s : float, m/s
        Nominal striker velocity.
    v0_std_m_s : float, m/s
        Per-shot scatter of the striker velocity (normal); 0 for none.
    v0_resolution_m_s : float, m/s
        Drawn velocities are rounded to this step (what a velocity gate reports); 0 keeps all digits.
    sample_rate_hz : float, Hz
        Recorder sample rate fs.
    pre_trigger_s, post_trigger_s : float, s
        Record kept before the trigger sample and from it on (``round(x fs)`` samples each).
    clock_phase : bool
        Random recorder clock phase, uniform in [0, 1/fs) (False: samples on the impact grid).
    angle_deg : float, degrees
        LDV beam angle to the chain axis; the LDV sees ``v cos(angle)``.
    scale_m_s_per_V : float, (m/s)/V
        Decoder sensitivity.
    lowpass_hz : float or None, Hz
        Decoder bandwidth (Butterworth cut-off); None for no filter.
    lowpass_order : int
        Butterworth order.
    ldv_noise : float
        White noise std on the LDV channel, as a fraction of the particle's peak ``|velocity|`` in the
        record (0.003 = 0.3 %).
    adc_bits : int
        ADC resolution (both channels).
    adc_range_V : float, V
        ADC full scale is ``+-adc_range_V``.
    overrange : {"inf", "clip"}
        What an over-range sample becomes: ``+-inf`` (the readers' over-range value, seen by
        ``Shot.saturated``) or the rail value.
    trigger_peak_V : float, V
        Peak of the trigger (sensor bead) voltage at the nominal v0.
    trigger_noise_V : float, V
        White noise std on the trigger channel.
    trigger_level_V : float, V
        Trigger level (rising edge); must lie below the peak.
    trigger_polarity : {1, -1}
        Sign of the sensor voltage under compression (the recorder triggers on the rising edge of
        ``polarity * voltage``).
    damping : float or None, N s/m
        Dashpot on every contact (see :func:`sim.simulate`); forces one simulation per shot.
    hertz_rescale : bool
        Without damping, serve every shot from one nominal simulation by the Hertz rescaling
        (False: simulate every impact velocity; for checks).
    oversample : int
        Analog (filter) grid and simulator output at ``oversample * sample_rate_hz``.
    sim_dt_s : float, s
        Integration step (it is reduced by :func:`sim.simulate` to divide the output interval).
    sim_method : str
        Integrator (``"rk4"``, ``"rkn4"``, ``"verlet"``; damping needs ``"rk4"``).
    sensor_mass_g : float or None, g
        Measured mass of bead 1 (embedded piezo); None: a plain bead.
    striker_diameter_mm : float or None, mm
        None: identical to bead 1 (the paper's striker is a heavy bead).
    dissipation : sim.Dissipation, str or None
        A dissipative contact law and/or on-site drag on the simulated chain (:class:`sim.Dissipation`, or its
        text ``"kuwabara-kono:A=1.05e-7"``, ``"none:drag_tau=0.02"``); then every shot is simulated at its own
        v0 (a dissipative chain is not self-similar) and truth.json gains the law and the lossless and
        dissipative leading-pulse energies. Not with ``damping``; needs ``sim_method="rk4"``.
    v0_groups_m_s : tuple of float or None, m/s
        Several nominal striker velocities in one folder: each particle gets ``repetitions`` shots per group
        (repetition numbers run on across the groups), each shot's v0 drawn around its group's nominal
        (``v0_std_m_s``). None: one group at ``v0_m_s``. ``v0_m_s`` stays the experiment's nominal v0.
    diameter_tol_mm : float, mm
        Per-bead diameter scatter: each bead's actual diameter is drawn once (uniform within +- tol, seeded,
        the same in every shot, like a real chain); experiment.toml keeps the nominal diameters, truth.json
        the actual ones. 0: none.
    """

    v0_m_s: float = _d.V0_M_S
    v0_std_m_s: float = _d.V0_STD_M_S
    v0_resolution_m_s: float = 1e-6
    sample_rate_hz: float = 1e6
    pre_trigger_s: float = 0.2e-3
    post_trigger_s: float = 1.8e-3
    clock_phase: bool = True
    angle_deg: float = _d.ANGLE_DEG
    scale_m_s_per_V: float = _d.SCALE_M_S_PER_V
    lowpass_hz: float | None = 200e3
    lowpass_order: int = 4
    ldv_noise: float = 0.003
    adc_bits: int = 12
    adc_range_V: float = 10.0
    overrange: str = "inf"
    trigger_peak_V: float = 4.0
    trigger_noise_V: float = 5e-3
    trigger_level_V: float = 0.5
    trigger_polarity: int = 1
    damping: float | None = None
    hertz_rescale: bool = True
    oversample: int = 10
    sim_dt_s: float = _d.DT_S
    sim_method: str = _d.METHOD
    sensor_mass_g: float | None = None
    striker_diameter_mm: float | None = None
    dissipation: object = None
    v0_groups_m_s: tuple | None = None
    diameter_tol_mm: float = 0.0

    def __post_init__(self):
        def num(name, *, lo=None, lo_open=True, hi=None, allow_none=False):
            v = getattr(self, name)
            if v is None and allow_none:
                return
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
                raise ValueError(f"SynthConfig.{name} = {v!r}: expected a finite number")
            if lo is not None and (v <= lo if lo_open else v < lo):
                raise ValueError(f"SynthConfig.{name} = {v!r}: expected {'>' if lo_open else '>='} {lo}")
            if hi is not None and not v < hi:
                raise ValueError(f"SynthConfig.{name} = {v!r}: expected < {hi}")
            object.__setattr__(self, name, float(v))

        num("v0_m_s", lo=0)
        num("v0_std_m_s", lo=0, lo_open=False)
        num("v0_resolution_m_s", lo=0, lo_open=False)
        if self.v0_m_s - 6 * self.v0_std_m_s <= 0:
            raise ValueError(f"SynthConfig.v0_std_m_s = {self.v0_std_m_s!r} m/s is too large for v0_m_s = "
                             f"{self.v0_m_s!r} m/s: striker velocities would come out <= 0; need v0 - 6 std > 0")
        num("sample_rate_hz", lo=0)
        num("pre_trigger_s", lo=0, lo_open=False)
        num("post_trigger_s", lo=0)
        num("angle_deg", lo=0, lo_open=False, hi=90)
        num("scale_m_s_per_V", lo=0)
        num("lowpass_hz", lo=0, allow_none=True)
        num("ldv_noise", lo=0, lo_open=False)
        num("adc_range_V", lo=0)
        num("trigger_peak_V", lo=0)
        num("trigger_noise_V", lo=0, lo_open=False)
        num("trigger_level_V", lo=0)
        num("damping", lo=0, lo_open=False, allow_none=True)
        num("sim_dt_s", lo=0)
        num("sensor_mass_g", lo=0, allow_none=True)
        num("striker_diameter_mm", lo=0, allow_none=True)
        for name, lo, hi in (("lowpass_order", 1, 20), ("adc_bits", 2, 32), ("oversample", 1, 1000)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ValueError(f"SynthConfig.{name} = {v!r}: expected an integer in [{lo}, {hi}]")
            object.__setattr__(self, name, int(v))
        if self.trigger_polarity not in (1, -1) or isinstance(self.trigger_polarity, bool):
            raise ValueError(f"SynthConfig.trigger_polarity = {self.trigger_polarity!r}: expected 1 or -1")
        if self.overrange not in ("inf", "clip"):
            raise ValueError(f"Unknown overrange: {self.overrange!r}; use 'inf' or 'clip'")
        if self.trigger_level_V >= self.trigger_peak_V:
            raise ValueError(f"SynthConfig.trigger_level_V = {self.trigger_level_V!r} V is not below "
                             f"trigger_peak_V = {self.trigger_peak_V!r} V: the recorder would never trigger")
        if self.lowpass_hz is not None and self.lowpass_hz >= 0.5 * self.oversample * self.sample_rate_hz:
            raise ValueError(f"SynthConfig.lowpass_hz = {self.lowpass_hz!r} Hz is not below the Nyquist frequency "
                             f"of the analog grid ({0.5 * self.oversample * self.sample_rate_hz:g} Hz); "
                             "raise oversample")
        if not isinstance(self.hertz_rescale, bool) or not isinstance(self.clock_phase, bool):
            raise ValueError("SynthConfig.hertz_rescale and clock_phase must be booleans")
        num("diameter_tol_mm", lo=0, lo_open=False)
        if self.dissipation is not None:
            import sim      # lazy: SynthConfig() itself must not load numba (the CLI builds one at start-up)
            d = self.dissipation
            if isinstance(d, str):
                d = sim.Dissipation.parse(d)
            if not isinstance(d, sim.Dissipation):
                raise ValueError(f"SynthConfig.dissipation = {d!r}: expected a sim.Dissipation, its text "
                                 "('kuwabara-kono:A=1.05e-7') or None")
            if self.damping is not None:
                raise ValueError("SynthConfig: give damping (the dashpot shorthand) or dissipation, not both")
            if self.sim_method != "rk4":
                raise ValueError(f"SynthConfig.dissipation needs sim_method='rk4', not {self.sim_method!r}")
            object.__setattr__(self, "dissipation", d)
        if self.v0_groups_m_s is not None:
            g = self.v0_groups_m_s
            vals = [g] if isinstance(g, (int, float)) and not isinstance(g, bool) else list(g)
            ok = bool(vals) and all(not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))
                                    and math.isfinite(v) and v > 0 for v in vals)
            if not ok:
                raise ValueError(f"SynthConfig.v0_groups_m_s = {g!r}: expected one or more finite velocities > 0 "
                                 "(m/s)")
            vals = tuple(float(v) for v in vals)
            if len(set(vals)) != len(vals):
                raise ValueError(f"SynthConfig.v0_groups_m_s = {g!r}: a velocity repeats")
            if min(vals) - 6 * self.v0_std_m_s <= 0:
                raise ValueError(f"SynthConfig.v0_std_m_s = {self.v0_std_m_s!r} m/s is too large for the group at "
                                 f"{min(vals)!r} m/s; need v0 - 6 std > 0")
            object.__setattr__(self, "v0_groups_m_s", vals)

    @property
    def n_pre(self) -> int:
        """Samples before the trigger sample."""
        return int(round(self.pre_trigger_s * self.sample_rate_hz))

    @property
    def n_samples(self) -> int:
        """Samples per record (pre-trigger + post-trigger)."""
        return self.n_pre + int(round(self.post_trigger_s * self.sample_rate_hz))

    @property
    def adc_lsb_V(self) -> float:
        """ADC step, V."""
        return 2.0 * self.adc_range_V / 2.0 ** self.adc_bits

    @property
    def rescaled(self) -> bool:
        """True when one nominal simulation serves every shot (no damping, no dissipation, ``hertz_rescale``)."""
        return self.hertz_rescale and self.damping is None and self.dissipation is None

    @property
    def groups(self) -> tuple:
        """Nominal striker velocities of the shot groups, m/s (``(v0_m_s,)`` without ``v0_groups_m_s``)."""
        return self.v0_groups_m_s if self.v0_groups_m_s is not None else (self.v0_m_s,)

    @property
    def extended(self) -> bool:
        """True when any of ``dissipation``, ``v0_groups_m_s``, ``diameter_tol_mm`` is set (truth.json then has
        the extra keys; without them the output is what it always was, byte for byte)."""
        return self.dissipation is not None or self.v0_groups_m_s is not None or self.diameter_tol_mm > 0

    def as_dict(self) -> dict:
        """Every field by name, JSON- and TOML-ready: the new fields only when set, ``dissipation`` as its text."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _NEW_FIELDS and v == f.default:
                continue
            if f.name == "dissipation":
                v = v.spec
            elif f.name == "v0_groups_m_s":
                v = list(v)
            out[f.name] = v
        return out


#: Fields added with the dissipative synth (left out of truth.json and experiment.toml at their defaults).
_NEW_FIELDS = ("dissipation", "v0_groups_m_s", "diameter_tol_mm")


@dataclass
class SynthRun:
    """A generated synthetic experiment, ready to write.

    Attributes
    ----------
    shots : ShotSet
        The shots (channels ``ldv`` and ``trigger`` in V, on the recorder's axis), with the experiment.
    experiment : Experiment
        Chain, striker, LDV and trigger setup (``[synth]`` table in ``extra``).
    truth : dict
        The truth.json content (``file`` of each shot filled in by :func:`write_folder`).
    config : SynthConfig
    """

    shots: ShotSet
    experiment: Experiment
    truth: dict
    config: SynthConfig = field(default_factory=SynthConfig)


# ------------------------------------------------------------------------------------ building blocks
def quantize(x, *, bits=12, full_scale_V=10.0, overrange="inf"):
    """ADC model: round to the nearest of ``2**bits`` levels over ``+-full_scale_V``.

    Parameters
    ----------
    x : ndarray, V
    bits : int
    full_scale_V : float, V
    overrange : {"inf", "clip"}
        Beyond the codes: ``+-inf`` or the rail value.

    Returns
    -------
    ndarray, V
        ``code * lsb`` with ``lsb = 2 full_scale_V / 2**bits`` and codes in
        ``[-2**(bits-1), 2**(bits-1) - 1]``; over-range samples as chosen.

    Examples
    --------
    >>> quantize(np.array([0.0049, 12.0, -0.001]), bits=12, full_scale_V=10.0).tolist()
    [0.0048828125, inf, 0.0]
    """
    if overrange not in ("inf", "clip"):
        raise ValueError(f"Unknown overrange: {overrange!r}; use 'inf' or 'clip'")
    lsb = 2.0 * full_scale_V / 2.0 ** bits
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    code = np.rint(np.asarray(x, dtype=np.float64) / lsb)
    over, under = code > hi, code < lo
    out = np.clip(code, lo, hi) * lsb + 0.0       # + 0.0: no negative zeros
    if overrange == "inf":
        out[over] = np.inf
        out[under] = -np.inf
    return out


def decoder_sos(cfg: SynthConfig):
    """Second-order sections of the decoder low-pass on the analog grid (None without a filter)."""
    if cfg.lowpass_hz is None:
        return None
    from scipy import signal     # lazy: the CLI imports this module at start-up (scipy.signal ~0.5 s)
    return signal.butter(cfg.lowpass_order, cfg.lowpass_hz, btype="low", output="sos",
                         fs=cfg.oversample * cfg.sample_rate_hz)


def decoder_delay(cfg: SynthConfig) -> float:
    """DC group delay of the decoder low-pass, s (0 without a filter).

    Computed from the filter's step response moments: the group delay at f -> 0 equals the
    centroid of the impulse response, ``sum(k h[k]) / sum(h[k]) / fs``.
    """
    sos = decoder_sos(cfg)
    if sos is None:
        return 0.0
    from scipy import signal     # lazy: the CLI imports this module at start-up (scipy.signal ~0.5 s)
    fs = cfg.oversample * cfg.sample_rate_hz
    n = int(40 * fs / cfg.lowpass_hz) + 64
    imp = np.zeros(n)
    imp[0] = 1.0
    h = signal.sosfilt(sos, imp)
    return float(np.sum(np.arange(n) * h) / np.sum(h) / fs)


