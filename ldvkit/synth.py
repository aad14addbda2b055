"""Synthetic experiment: simulated chain motion turned into the shots an LDV run would record.

For every measured particle and repetition, :func:`generate` draws a striker velocity around the
nominal, takes the particle's velocity and the sensor bead's contact forces from the bundled
simulator :mod:`sim`, and passes them through a model of the acquisition chain:

1. **Chain response.** Without damping ONE simulation per chain serves every shot, through the exact
   Hertz rescaling (``s = v0 / v_nom``: ``t -> t s^(-1/5)``, ``v -> v s``, ``F -> F s^(6/5)``; DESIGN.md).
   With ``damping`` (or ``hertz_rescale=False``) each shot's impact velocity is simulated on its own.
   The simulator writes ``oversample * sample_rate_hz`` samples per second (10 MHz by default); a
   cubic spline through them gives the motion at any instant, so the random clock phase below is real
   sub-sample information, not a rounding of the simulation grid.
2. **Recorder clock.** The recorder samples at ``T_j = phase + j / fs`` (true time ``T``, 0 = impact),
   with ``phase`` uniform in ``[0, 1/fs)`` (``clock_phase=False``: 0).
3. **Trigger channel** (the piezo sensor bead, bead 1): ``polarity * gain * (F_s1 + F_12) / 2``, the
   mean of its two contact forces (striker-bead 1 and bead 1-bead 2), with ``gain`` (V/N) set so the
   nominal-v0 peak is ``trigger_peak_V``; white noise ``trigger_noise_V`` (std), then the ADC. The
   piezo and its input are taken as wide-band (no low-pass). The recorder triggers on its own samples:
   the first sample (after the trigger channel was below the level) whose recorded value is
   ``>= trigger_level_V`` becomes the recorded ``t = 0``; ``pre_trigger_s`` before and
   ``post_trigger_s`` from it are kept (0.2 ms + 1.8 ms at 1 MHz: 2000 samples, 200 before t = 0).
   So the true impact lies ``phase + j*/fs`` before the recorded t = 0: an amplitude-dependent delay
   (the force needs time to reach the level, and that time scales with v0) plus the clock phase.
4. **LDV channel.** ``v cos(angle_deg) / scale_m_s_per_V`` volts, through the decoder's bandwidth: a
   ``lowpass_order`` Butterworth low-pass at ``lowpass_hz`` applied *causally* (``scipy.signal.sosfilt``
   from rest, the chain being at rest before the impact) on a grid ``oversample`` times finer than the
   recorder's and aligned with its clock, then sampled by the recorder; white noise of std
   ``ldv_noise`` x the particle's peak |velocity| in the record (in volts: x cos/scale); then the ADC.
   The filter delays the signal by its group delay (about 2.1 us for 4th order at 200 kHz); it is
   written to ``experiment.toml`` as ``[ldv] delay_s`` (DC group delay) so analyses can remove it.
5. **ADC.** ``adc_bits`` over ``+-adc_range_V``: ``code = round(V / lsb)``, ``lsb = 2 range / 2^bits``,
   codes in ``[-2^(bits-1), 2^(bits-1) - 1]``, value ``code * lsb``. Beyond the codes the sample is
   over-range: ``overrange="inf"`` (default) stores ``+-inf`` (what readers load for an instrument's
   over-range marker, so ``Shot.saturated`` and quality control see it; the native writer writes
   ``inf``), ``overrange="clip"`` stores the rail value (the shot then looks valid: a flat top).

The recorded time axis is ``(k - n_pre) / fs``, ``k = 0 .. n - 1``; t = 0 is the trigger sample.

Randomness comes from one ``numpy.random.SeedSequence(seed)``: the same seed (and configuration)
gives identical shots and identical files bit for bit; ``seed=None`` draws fresh entropy, recorded in
the truth so the run can be repeated.

truth.json (``ldvkit_synth_truth``: 1)
--------------------------------------
What an analysis of the folder should recover, written beside the shots (readers list it as an
ignored file). Floats are rounded to 7 significant digits. Keys:

``ldvkit_synth_truth``
    1 (schema version).
``ldvkit_version``, ``numpy_version``, ``scipy_version``, ``case``, ``seed``
    Versions that made the file (bit-for-bit reproduction needs the same numpy and scipy), paper case
    name (or null), and the SeedSequence entropy actually used.
``config``
    Every :class:`SynthConfig` field (null where unset), plus ``n_beads``, ``particles``,
    ``repetitions``, ``format``.
``trigger_gain_V_per_N``, ``ldv_delay_s``, ``adc_lsb_V``
    Sensor-bead gain (V per N of mean contact force), DC group delay of the decoder low-pass (s) and
    the ADC step (V).
``shots``
    One entry per shot, in manifest order: ``file`` (as in shots.csv), ``particle``,
    ``repetition``, ``striker_velocity_m_s`` (the shot's v0, also in the manifest and header),
    ``impact_time_s`` (true impact instant on the file's own time axis, < 0 normally),
    ``trigger_time_s`` (instant the noise-free trigger voltage crosses ``trigger_level_V``, on the file's
    axis; within about one sample before t = 0), ``clock_phase_s``, ``ldv_noise_V`` and
    ``trigger_noise_V`` (noise std, V), ``peak_velocity_m_s`` (clean peak |v| in the record),
    ``saturated`` (list of channel names holding over-range samples).
``clean``
    Noise-free, not low-passed particle velocities at the NOMINAL v0: ``v0_m_s``, ``t_s``
    (uniform grid at ``sample_rate_hz``, t = 0 at impact, covering the record length),
    ``particles`` (the measured ones), ``velocity_m_s`` (n_p x n_t, m/s, along the chain axis, before
    the cosine). Each shot's clean velocity is, exactly without damping,
    ``v(t) = s * v_nom(t * s^(1/5))`` with ``s = striker_velocity_m_s / v0_m_s`` (t from its impact).
    With damping the nominal block is a damped run at the nominal v0 and the rescaling is approximate.

Examples
--------
>>> from ldvkit import synth
>>> run = synth.generate("R1", repetitions=2, particles=[1, 5], seed=7)   # doctest: +SKIP
>>> shot = run.shots[0]; shot.n_samples, shot.time[200]                   # doctest: +SKIP
(2000, 0.0)
>>> synth.write_folder(run, "r1_synth", format="native", gzip=True)       # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._files import default_permissions
from .experiment import ChainSpec, Experiment, LDVSpec, StrikerSpec, TriggerSpec
from .shot import Shot, ShotMeta, ShotSet

__all__ = ["SynthConfig", "SynthRun", "generate", "write_folder", "make_folder", "TRUTH_FILE",
           "TRUTH_VERSION", "FORMATS", "quantize", "decoder_sos", "decoder_delay", "rescaled_velocity"]

#: Name of the truth file written beside the shots.
TRUTH_FILE = "truth.json"
#: Version of the truth.json schema (key ``ldvkit_synth_truth``).
TRUTH_VERSION = 1
#: Output formats of :func:`write_folder`.
FORMATS = ("native", "keysight", "tektronix", "picoscope")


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
        White noise std on the LDV channel, as a fraction of the particle's peak |velocity| in the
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
    """

    v0_m_s: float = 0.94
    v0_std_m_s: float = 0.017
    v0_resolution_m_s: float = 1e-6
    sample_rate_hz: float = 1e6
    pre_trigger_s: float = 0.2e-3
    post_trigger_s: float = 1.8e-3
    clock_phase: bool = True
    angle_deg: float = 45.0
    scale_m_s_per_V: float = 0.125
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
    sim_dt_s: float = 1e-7
    sim_method: str = "rk4"
    sensor_mass_g: float | None = None
    striker_diameter_mm: float | None = None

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
        """True when one nominal simulation serves every shot (no damping and ``hertz_rescale``)."""
        return self.hertz_rescale and self.damping is None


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
    from scipy import signal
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
    from scipy import signal
    fs = cfg.oversample * cfg.sample_rate_hz
    n = int(40 * fs / cfg.lowpass_hz) + 64
    imp = np.zeros(n)
    imp[0] = 1.0
    h = signal.sosfilt(sos, imp)
    return float(np.sum(np.arange(n) * h) / np.sum(h) / fs)


def rescaled_velocity(t_s, v_nominal, v0_nominal, v0):
    """Hertz rescaling of a velocity history to another impact velocity.

    Parameters
    ----------
    t_s : ndarray, shape (n_t,), s
        Uniform time grid, t = 0 at impact, of ``v_nominal``.
    v_nominal : ndarray, shape (..., n_t), m/s
        Velocities at the impact velocity ``v0_nominal``.
    v0_nominal, v0 : float, m/s

    Returns
    -------
    ndarray, shape (..., n_t), m/s
        ``s * v_nom(t s^(1/5))``, ``s = v0 / v0_nominal``, on the same grid (linear interpolation;
        NaN beyond the nominal grid).
    """
    t = np.asarray(t_s, dtype=float)
    vn = np.asarray(v_nominal, dtype=float)
    s = float(v0) / float(v0_nominal)
    x = t * s ** 0.2
    flat = vn.reshape(-1, vn.shape[-1])
    out = np.vstack([np.interp(x, t, row, right=np.nan) for row in flat])
    return s * out.reshape(vn.shape)


class _Response:
    """Noise-free motion of one chain at one simulated impact velocity, at any instant (cubic spline)."""

    def __init__(self, chain, striker_radius, v0, cfg: SynthConfig, t_end, particles):
        import sim
        from scipy.interpolate import make_interp_spline
        fs_sim = cfg.oversample * cfg.sample_rate_hz
        res = sim.simulate(chain, t_end, striker=sim.Striker(velocity=v0, radius=striker_radius),
                           dt=min(cfg.sim_dt_s, 1.0 / fs_sim), method=cfg.sim_method, sample_rate=fs_sim,
                           damping=cfg.damping)
        self.v0 = float(v0)
        self.t = res.t
        self.t_end = float(res.t[-1])
        self.particles = list(particles)
        self.v = res.v[[p - 1 for p in particles]]
        f = res.forces()
        # bead 1's two contacts: striker-bead 1 (row 0, no left wall) and bead 1-bead 2 (or bead 1-wall)
        self.f_mean = 0.5 * (f[0] + f[1]) if f.shape[0] > 1 else f[0]
        self._vspl = make_interp_spline(self.t, self.v.T, k=3, axis=0)
        self._fspl = make_interp_spline(self.t, self.f_mean, k=3)
        self.energy_error = res.energy_error() if cfg.damping is None else None

    def _x(self, T, v0):
        s = v0 / self.v0
        x = np.asarray(T, dtype=float) * s ** 0.2
        if x.size and x.max() > self.t_end * (1 + 1e-12):
            raise RuntimeError(f"internal: asked for t = {x.max():.6g} s beyond the simulated {self.t_end:.6g} s")
        return s, x

    def velocity(self, i, T, v0):
        """Velocity of particle index `i` (into ``particles``) at true times T for impact velocity v0, m/s."""
        s, x = self._x(T, v0)
        out = np.zeros(x.shape)
        m = x > 0
        if m.any():
            c = self._vspl.c[:, i]
            from scipy.interpolate import BSpline
            out[m] = s * BSpline(self._vspl.t, c, 3, extrapolate=False)(x[m])
        return out

    def force(self, T, v0):
        """Mean of bead 1's two contact forces at true times T for impact velocity v0, N."""
        s, x = self._x(T, v0)
        out = np.zeros(x.shape)
        m = x > 0
        out[m] = s ** 1.2 * self._fspl(x[m])
        return out


def _r7(x):
    """Round to 7 significant digits (JSON compactness); None and non-finite pass as None/str."""
    if x is None:
        return None
    x = float(x)
    if not math.isfinite(x):
        return None
    return float(f"{x:.7g}")


def _chain_spec(chain, cfg: SynthConfig) -> ChainSpec:
    """The experiment.toml chain of a sim.Chain (refusing what experiment.toml cannot say)."""
    import sim
    if chain.wall_left:
        raise ValueError("synth: a chain with a left wall cannot be struck (the striker hits bead 1)")
    mat = chain.material
    diam = [round(float(r) * 2e3, 9) for r in chain.radii]
    named = mat == sim.CHROME_STEEL
    spec = ChainSpec(diameters_mm=diam, E_Pa=mat.E, nu=mat.nu, rho_kg_m3=mat.rho,
                     material="chrome_steel" if named else None, wall=bool(chain.wall_right),
                     sensor_mass_g=cfg.sensor_mass_g)
    plain = spec.masses_kg()
    m = np.asarray(chain.masses, dtype=float)
    if not np.allclose(m[1:], plain[1:], rtol=1e-9, atol=0):
        i = int(np.flatnonzero(~np.isclose(m[1:], plain[1:], rtol=1e-9, atol=0))[0]) + 2
        raise ValueError(f"synth: bead {i} has mass {m[i - 1]!r} kg, not the sphere mass {plain[i - 1]!r} kg; "
                         "experiment.toml can only override bead 1 (sensor_mass_g)")
    if cfg.sensor_mass_g is None and not math.isclose(m[0], plain[0], rel_tol=1e-9):
        spec.sensor_mass_g = float(m[0] * 1e3)
    return spec


def _resolve_chain(case_or_chain, n_beads, cfg):
    import sim
    if isinstance(case_or_chain, str):
        chain = sim.paper_chain(case_or_chain, n_beads)
        case = chain.name
    elif isinstance(case_or_chain, sim.Chain):
        if n_beads is not None:
            raise ValueError("synth: n_beads is for a paper case name; the chain given already has its beads")
        chain = case_or_chain
        case = chain.name if chain.name in sim.PAPER_CASES else None
    elif isinstance(case_or_chain, ChainSpec):
        chain = case_or_chain.to_sim()
        case = None
    else:
        raise ValueError(f"synth: expected a paper case name ({', '.join(sim.PAPER_CASES)}), a sim.Chain or a "
                         f"ChainSpec, got {type(case_or_chain).__name__}")
    spec = _chain_spec(chain, cfg)
    return spec, spec.to_sim(), case


def _parse_particles(particles, n_beads):
    if particles is None:
        return list(range(1, n_beads + 1))
    out = []
    for p in particles:
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or not 1 <= p <= n_beads:
            raise ValueError(f"synth: particle {p!r} is not a bead number in 1..{n_beads}")
        out.append(int(p))
    if len(set(out)) != len(out):
        raise ValueError(f"synth: particles {out} repeat a bead")
    if not out:
        raise ValueError("synth: particles is empty")
    return out


# ------------------------------------------------------------------------------------ generation
def generate(case_or_chain, *, repetitions=5, particles=None, config=None, seed=None, n_beads=None,
             progress=False) -> SynthRun:
    """Generate the shots of a synthetic LDV experiment.

    Parameters
    ----------
    case_or_chain : str, sim.Chain or ChainSpec
        A paper case (``"AR1"``, ``"R1"``, ``"AR2"``, ``"R2"``; :func:`sim.paper_chain`) or a chain.
    repetitions : int
        Shots per particle.
    particles : sequence of int, optional
        Measured particles (1-based); default every bead.
    config : SynthConfig, optional
        Acquisition parameters (default :class:`SynthConfig()`).
    seed : int, optional
        Seed of the ``numpy.random.SeedSequence``; same seed and config give identical shots.
    n_beads : int, optional
        Chain length for a paper case (default the paper's experimental length, 32/34/38/39).
    progress : bool
        Show a tqdm bar over the shots.

    Returns
    -------
    SynthRun
        Shots ordered particle by particle, repetition by repetition.

    Raises
    ------
    ValueError
        For a bad case, particle list, repetition count or configuration, or when a shot's trigger
        voltage never reaches the trigger level.
    """
    cfg = SynthConfig() if config is None else config
    if not isinstance(cfg, SynthConfig):
        raise ValueError(f"synth: config must be a SynthConfig, got {type(cfg).__name__}")
    if isinstance(repetitions, bool) or not isinstance(repetitions, (int, np.integer)) or repetitions < 1:
        raise ValueError(f"synth: repetitions = {repetitions!r}; expected an integer >= 1")
    spec, chain, case = _resolve_chain(case_or_chain, n_beads, cfg)
    parts = _parse_particles(particles, chain.n_beads)
    striker_d = cfg.striker_diameter_mm if cfg.striker_diameter_mm is not None else spec.diameters_mm[0]
    striker_r = striker_d * 0.5e-3

    ss = np.random.SeedSequence(seed)
    v0_ss, *shot_ss = ss.spawn(1 + len(parts) * repetitions)
    v0s = np.random.default_rng(v0_ss).normal(cfg.v0_m_s, cfg.v0_std_m_s, size=len(parts) * repetitions)
    if cfg.v0_resolution_m_s > 0:
        v0s = np.round(v0s / cfg.v0_resolution_m_s) * cfg.v0_resolution_m_s
        v0s = np.array([float(f"{v:.12g}") for v in v0s])
    if np.any(v0s <= 0):
        raise ValueError(f"synth: a drawn striker velocity is <= 0 ({v0s.min()!r} m/s); reduce v0_std_m_s")

    fs = cfg.sample_rate_hz
    n_pre, n = cfg.n_pre, cfg.n_samples
    margin = 0.3e-3 + 4.0 / fs
    span_true = cfg.pre_trigger_s + cfg.post_trigger_s + margin      # true time each shot may need
    smax = max(1.0, float(v0s.max()) / cfg.v0_m_s)
    t_end_nom = span_true * smax ** 0.2
    nominal = _Response(chain, striker_r, cfg.v0_m_s, cfg, t_end_nom, parts)
    gain = cfg.trigger_peak_V / float(np.max(nominal.f_mean))        # V per N
    sos = decoder_sos(cfg)
    cosa = math.cos(math.radians(cfg.angle_deg))
    N = cfg.oversample
    lsb = cfg.adc_lsb_V

    def adc(x):
        return quantize(x, bits=cfg.adc_bits, full_scale_V=cfg.adc_range_V, overrange=cfg.overrange)

    source = f"ldvkit synth {_version()} seed={ss.entropy}" + (f" case={case}" if case else "")
    shots, entries = [], []
    it = [(p, r) for p in parts for r in range(1, repetitions + 1)]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(it), unit="shot", desc="synth", leave=False)
    for k, (p, rep) in enumerate(it):
        v0 = float(v0s[k])
        if cfg.rescaled:
            resp = nominal
        else:
            resp = _Response(chain, striker_r, v0, cfg, span_true, parts)
        rng = np.random.default_rng(shot_ss[k])
        phase = float(rng.uniform(0.0, 1.0 / fs)) if cfg.clock_phase else 0.0
        s02 = (v0 / resp.v0) ** 0.2
        t_cover = resp.t_end / s02                                    # true time simulated at this v0
        j_lo = -2 * n_pre - 1
        j_hi = int(math.floor((t_cover - phase) * fs))
        jj = np.arange(j_lo, j_hi + 1)
        T = phase + jj / fs
        trig_clean = cfg.trigger_polarity * gain * resp.force(np.maximum(T, 0.0), v0)
        trig_noise = rng.normal(0.0, 1.0, size=jj.size) * cfg.trigger_noise_V
        trig_rec = adc(trig_clean + trig_noise)
        # the recorder triggers on its own samples: first sample >= level after being below it
        # (armed from n_pre samples before the impact's sample on, so a full pre-trigger segment exists)
        seen = cfg.trigger_polarity * trig_rec >= cfg.trigger_level_V
        hits = np.flatnonzero(seen[1:] & ~seen[:-1]) + 1
        hits = hits[hits >= n_pre]
        if hits.size == 0:
            raise ValueError(f"synth: particle {p}, repetition {rep} (v0 = {v0:.6g} m/s): the trigger voltage "
                             f"never reaches trigger_level_V = {cfg.trigger_level_V} V")
        i_trig = int(hits[0])
        j_trig = int(jj[i_trig])
        j_first, j_last = j_trig - n_pre, j_trig - n_pre + n - 1
        if j_last > j_hi:
            raise ValueError(f"synth: particle {p}, repetition {rep}: the trigger fired "
                             f"{(phase + j_trig / fs) * 1e3:.3g} ms after the impact, too late for the "
                             f"simulated span; lower trigger_level_V or raise trigger_peak_V")
        sl = slice(i_trig - n_pre, i_trig - n_pre + n)
        trigger_V = trig_rec[sl]

        # analog trigger crossing (noise-free), on the true time axis
        clean_seen = cfg.trigger_polarity * trig_clean >= cfg.trigger_level_V
        ic = int(np.argmax(clean_seen))
        def level_gap(x):
            return gain * resp.force(np.atleast_1d(x), v0)[0] - cfg.trigger_level_V
        t_cross = _crossing(level_gap, max(T[ic - 1], 0.0), T[ic]) if clean_seen.any() else float("nan")

        # LDV: causal low-pass on the analog grid (from rest, before the impact), then sampled
        ia = parts.index(p)
        jf0 = min(j_first, -1)
        nf = (j_last - jf0) * N + 1
        Tf = phase + (jf0 + np.arange(nf) / N) / fs
        vf = resp.velocity(ia, Tf, v0)
        inrec = Tf >= phase + j_first / fs
        peak = float(np.max(np.abs(vf[inrec]))) if inrec.any() else 0.0
        analog = vf * (cosa / cfg.scale_m_s_per_V)
        if sos is not None:
            from scipy import signal
            analog = signal.sosfilt(sos, analog)
        sampled = analog[(j_first - jf0) * N::N][:n]
        sigma_ldv = cfg.ldv_noise * peak * cosa / cfg.scale_m_s_per_V
        ldv_V = adc(sampled + rng.normal(0.0, 1.0, size=n) * sigma_ldv)

        time = (np.arange(n) - n_pre) / fs
        t_shift = phase + j_trig / fs                               # true time of the recorded t = 0
        meta = ShotMeta(particle=p, repetition=rep, angle_deg=cfg.angle_deg, scale_m_s_per_V=cfg.scale_m_s_per_V,
                        striker_velocity_m_s=v0, ldv_channel="ldv", trigger_channel="trigger", source=source,
                        format=None, case=case)
        shot = Shot(time, {"ldv": ldv_V, "trigger": trigger_V}, {"ldv": "V", "trigger": "V"}, meta)
        shot.log(f"synth: generated ({source})")
        shots.append(shot)
        entries.append({"file": None, "particle": p, "repetition": rep, "striker_velocity_m_s": v0,
                        "impact_time_s": _r7(-t_shift), "trigger_time_s": _r7(t_cross - t_shift),
                        "clock_phase_s": _r7(phase), "ldv_noise_V": _r7(sigma_ldv),
                        "trigger_noise_V": _r7(cfg.trigger_noise_V), "peak_velocity_m_s": _r7(peak),
                        "saturated": shot.saturated_channels()})
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()

    # truth: clean nominal velocities on the recorder's grid from the impact
    n_clean = n + 1
    t_clean = np.arange(n_clean) / fs
    v_clean = np.vstack([nominal.velocity(i, t_clean, cfg.v0_m_s) for i in range(len(parts))])
    delay = decoder_delay(cfg)
    conf = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}
    truth = {
        "ldvkit_synth_truth": TRUTH_VERSION,
        "ldvkit_version": _version(),
        "numpy_version": np.__version__,
        "scipy_version": _scipy_version(),
        "case": case,
        "seed": int(ss.entropy) if isinstance(ss.entropy, int) else ss.entropy,
        "config": {**conf, "n_beads": chain.n_beads, "particles": parts, "repetitions": int(repetitions),
                   "format": None},
        "trigger_gain_V_per_N": _r7(gain),
        "ldv_delay_s": _r7(delay),
        "adc_lsb_V": lsb,
        "nominal_energy_error": _r7(nominal.energy_error),
        "shots": entries,
        "clean": {"v0_m_s": cfg.v0_m_s, "t_s": [_r7(x) for x in t_clean], "particles": parts,
                  "velocity_m_s": [[_r7(x) for x in row] for row in v_clean]},
    }
    synth_table = {"seed": str(ss.entropy), "generator": source}
    if case:
        synth_table["case"] = case
    for k_, v_ in conf.items():
        if v_ is not None:
            synth_table[k_] = v_
    experiment = Experiment(
        chain=spec, striker=StrikerSpec(float(striker_d), cfg.v0_m_s),
        ldv=LDVSpec(angle_deg=cfg.angle_deg, scale_m_s_per_V=cfg.scale_m_s_per_V, channel="ldv",
                    delay_s=float(f"{delay:.6g}")),
        trigger=TriggerSpec(channel="trigger", polarity=cfg.trigger_polarity),
        extra={"synth": synth_table})
    return SynthRun(ShotSet(shots, experiment), experiment, truth, cfg)


def _crossing(f, a, b):
    """Root of f in [a, b] (f(a) < 0 <= f(b)) by Brent's method, s."""
    from scipy.optimize import brentq
    fa, fb = f(a), f(b)
    if fb == 0:
        return float(b)
    if fa >= 0:
        return float(a)
    return float(brentq(f, a, b, xtol=1e-13, rtol=1e-12))


def _scipy_version() -> str:
    import scipy
    return scipy.__version__


def _version() -> str:
    from ._version import __version__
    return __version__


# ------------------------------------------------------------------------------------ writing
#: Channel names the readers give each format's LDV and trigger channels (LDV written first).
_FORMAT_CHANNELS = {"native": ("ldv", "trigger")}


def _format_channels(fmt):
    if fmt in _FORMAT_CHANNELS:
        return _FORMAT_CHANNELS[fmt]
    from .io import CHANNEL_NAMES
    name = CHANNEL_NAMES[fmt]
    return name(0), name(1)


def _native_digits(shot, lsb):
    """Fewest significant digits (>= 4) keeping the time axis exact and every ADC code recoverable."""
    t = shot.time
    chans = [shot.ldv, shot.trigger]
    codes = [np.rint(c[np.isfinite(c)] / lsb) for c in chans]
    for d in range(4, 18):
        f = f"%.{d}g"
        tt = np.array([float(f % x) for x in t.tolist()])
        if not np.array_equal(tt, t):
            continue
        ok = True
        for c, code in zip(chans, codes):
            fin = c[np.isfinite(c)]
            back = np.array([float(f % x) for x in fin.tolist()])
            if not np.array_equal(np.rint(back / lsb), code):
                ok = False
                break
        if ok:
            return d
    return None


def _shot_name(p, rep, width_p, width_r):
    return f"p{p:0{width_p}d}_r{rep:0{width_r}d}"


def _is_synth_folder(folder: Path):
    """Files of a folder written by :func:`write_folder` (None when it holds anything else)."""
    truth = folder / TRUTH_FILE
    try:
        data = json.loads(truth.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("ldvkit_synth_truth") is None:
        return None
    mine = {TRUTH_FILE, "experiment.toml", "shots.csv"}
    for e in data.get("shots", []):
        for f in str(e.get("file") or "").split("+"):
            if f:
                mine.add(f)
    present = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()}
    foreign = present - mine
    return None if foreign else present


def write_folder(run: SynthRun, folder, *, format="native", gzip=False, digits="auto", force=False) -> Path:  # noqa: A002
    """Write a synthetic run as a shot folder: experiment.toml, shots.csv, shot files, truth.json.

    The folder is built in a temporary sibling and renamed into place, so it appears complete or
    not at all.

    Parameters
    ----------
    run : SynthRun
        From :func:`generate`.
    folder : str or Path
        Output folder; must not exist or be empty, unless `force`.
    format : {"native", "keysight", "tektronix", "picoscope"}
        Shot file format (:func:`ldvkit.io.write_shot`). Native files are named ``pNN_rM.csv``;
        instrument files ``pNN_rM.csv`` in that instrument's layout, listed in shots.csv with the
        experiment.toml channels set to the instrument's names (``1``/``2``, ``CH1``/``CH2``,
        ``Channel A``/``Channel B``).
    gzip : bool
        Compress shot files (``.csv.gz``, deterministic: no name, mtime 0).
    digits : "auto", int or None
        Native only: significant digits of every value. ``"auto"``: the fewest that keep the time
        axis exact and every ADC code recoverable (``round(V / lsb)``); None: exact float round trip.
    force : bool
        Replace an existing folder, but only one written by this function before (it holds a
        synth ``truth.json`` and nothing but the files that truth lists); anything else is refused.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    ValueError
        Unknown format; a non-empty folder without `force`; a folder with foreign files.
    """
    from .io import write_shot
    if format not in FORMATS:
        raise ValueError(f"Unknown format: {format!r}; use one of {', '.join(FORMATS)}")
    if digits != "auto" and digits is not None and (isinstance(digits, bool) or not isinstance(digits, int)
                                                    or not 1 <= digits <= 17):
        raise ValueError(f"digits = {digits!r}: expected 'auto', None or an integer in 1..17")
    if format != "native" and digits not in ("auto", None):
        raise ValueError("digits applies to the native format only")
    folder = Path(folder)
    old_files = None
    if folder.exists():
        if not folder.is_dir():
            raise ValueError(f"{folder}: exists and is not a folder")
        if any(folder.iterdir()):
            if not force:
                raise ValueError(f"{folder}: folder is not empty; choose a new folder or use force "
                                 "(which replaces only a folder written by ldvkit synth)")
            old_files = _is_synth_folder(folder)
            if old_files is None:
                raise ValueError(f"{folder}: not a folder written by ldvkit synth (no synth {TRUTH_FILE}, or "
                                 "files it does not list); refusing to replace it")
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
    try:
        ldv_ch, trig_ch = _format_channels(format)
        exp = dataclasses.replace(run.experiment, ldv=dataclasses.replace(run.experiment.ldv, channel=ldv_ch),
                                  trigger=dataclasses.replace(run.experiment.trigger, channel=trig_ch))
        shots = list(run.shots)
        truth = json.loads(json.dumps(run.truth))
        truth["config"]["format"] = format
        wp = max(2, len(str(max(s.meta.particle for s in shots))))
        wr = max(1, len(str(max(s.meta.repetition for s in shots))))
        lsb = run.config.adc_lsb_V
        rows = ["file,particle,repetition,striker_velocity_m_s"]
        for shot, entry in zip(shots, truth["shots"]):
            name = _shot_name(shot.meta.particle, shot.meta.repetition, wp, wr) + ".csv" + (".gz" if gzip else "")
            kw = {}
            if format == "native":
                kw["digits"] = _native_digits(shot, lsb) if digits == "auto" else digits
            paths = write_shot(shot, tmp / name, format=format, **kw)
            rel = "+".join(p.relative_to(tmp).as_posix() for p in map(Path, paths))
            entry["file"] = rel
            rows.append(f"{rel},{shot.meta.particle},{shot.meta.repetition},{shot.meta.striker_velocity_m_s!r}")
        _write_text(tmp / "shots.csv", "\n".join(rows) + "\n")
        _write_text(tmp / "experiment.toml", exp.to_toml())
        _write_text(tmp / TRUTH_FILE, json.dumps(truth, separators=(",", ":"), allow_nan=False) + "\n")
        default_permissions(tmp)
        if old_files is not None:
            trash = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".old", dir=folder.parent))
            os.replace(folder, trash / "old")
            os.replace(tmp, folder)
            shutil.rmtree(trash)
        else:
            if folder.exists():
                folder.rmdir()              # empty
            os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _write_text(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def make_folder(case_or_chain, folder, *, repetitions=5, particles=None, config=None, seed=None, n_beads=None,
                format="native", gzip=False, digits="auto", force=False, progress=False) -> Path:  # noqa: A002
    """:func:`generate` then :func:`write_folder` (see both for the parameters).

    Returns
    -------
    Path
        The folder written.
    """
    run = generate(case_or_chain, repetitions=repetitions, particles=particles, config=config, seed=seed,
                   n_beads=n_beads, progress=progress)
    return write_folder(run, folder, format=format, gzip=gzip, digits=digits, force=force)
