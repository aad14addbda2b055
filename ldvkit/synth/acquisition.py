"""The acquisition model: the shots an LDV run would record, generated in memory (:func:`generate`).

Chain response from :mod:`sim` (one nominal simulation serves every shot through the exact Hertz
rescaling, :func:`sim.hertz_factors`), recorder clock, trigger channel, LDV channel through the
decoder's low-pass, noise and ADC: see :mod:`ldvkit.synth` for the model and the truth it records.
This module builds :class:`~ldvkit.shot.Shot` objects and never imports :mod:`ldvkit.io`
(writing files is :mod:`ldvkit.synth.folder`'s job).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy
import scipy.signal
from scipy.interpolate import BSpline, make_interp_spline
from scipy.optimize import brentq
from tqdm import tqdm

import sim

from .. import analysis
from .._version import __version__
from ..experiment import ChainSpec, Experiment, LDVSpec, StrikerSpec, TriggerSpec
from ..shot import Shot, ShotMeta, ShotSet
from ..surface import SurfaceMap
from .config import TRUTH_VERSION, SynthConfig, SynthRun, decoder_delay, decoder_sos, quantize

__all__ = ["generate", "rescaled_velocity"]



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
    f = sim.hertz_factors(float(v0), float(v0_nominal))      # the nominal field mapped onto v0
    x = t / f.t                                              # nominal time of each instant at v0
    flat = vn.reshape(-1, vn.shape[-1])
    out = np.vstack([np.interp(x, t, row, right=np.nan) for row in flat])
    return f.v * out.reshape(vn.shape)


class _Response:
    """Noise-free motion of one chain at one simulated impact velocity, at any instant (cubic spline)."""

    def __init__(self, chain, striker_radius, v0, cfg: SynthConfig, t_end, particles, ledger=True):
        fs_sim = cfg.oversample * cfg.sample_rate_hz
        res = sim.simulate(chain, t_end, striker=sim.Striker(velocity=v0, radius=striker_radius),
                           dt=min(cfg.sim_dt_s, 1.0 / fs_sim), method=cfg.sim_method, sample_rate=fs_sim,
                           damping=cfg.damping, dissipation=cfg.dissipation)
        self.v0 = float(v0)
        self.t = res.t
        self.t_end = float(res.t[-1])
        self.particles = list(particles)
        self.v = res.v[[p - 1 for p in particles]]
        # bead 1's two contacts: striker-bead 1 (row 0, no left wall) and bead 1-bead 2 (or bead 1-wall)
        f = res.forces() if cfg.dissipation is None else res.forces(contacts=range(min(2, chain.n_contacts(True))))
        self.f_mean = 0.5 * (f[0] + f[1]) if f.shape[0] > 1 else f[0]
        self._vspl = make_interp_spline(self.t, self.v.T, k=3, axis=0)
        self._fspl = make_interp_spline(self.t, self.f_mean, k=3)
        self.energy_error = res.energy_error() if cfg.damping is None and ledger else None

    def _x(self, T, v0):
        """Hertz factors from this simulation's v0 to `v0`, and the simulated time of each true time T."""
        f = sim.hertz_factors(v0, self.v0)
        x = np.asarray(T, dtype=float) / f.t
        if x.size and x.max() > self.t_end * (1 + 1e-12):
            raise RuntimeError(f"internal: asked for t = {x.max():.6g} s beyond the simulated {self.t_end:.6g} s")
        return f, x

    def velocity(self, i, T, v0):
        """Velocity of particle index `i` (into ``particles``) at true times T for impact velocity v0, m/s."""
        f, x = self._x(T, v0)
        out = np.zeros(x.shape)
        m = x > 0
        if m.any():
            c = self._vspl.c[:, i]
            out[m] = f.v * BSpline(self._vspl.t, c, 3, extrapolate=False)(x[m])
        return out

    def force(self, T, v0):
        """Mean of bead 1's two contact forces at true times T for impact velocity v0, N."""
        f, x = self._x(T, v0)
        out = np.zeros(x.shape)
        m = x > 0
        out[m] = f.F * self._fspl(x[m])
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
    if chain.wall_left:
        raise ValueError("synth: a chain with a left wall cannot be struck (the striker hits bead 1)")
    mat = chain.material
    diam = [round(float(r) * 2e3, 9) for r in chain.radii]
    name = next((k for k, known in sim.MATERIALS.items() if known == mat), None)    # experiment.toml names it
    spec = ChainSpec(diameters_mm=diam, E_Pa=mat.E, nu=mat.nu, rho_kg_m3=mat.rho,
                     material=name, wall=bool(chain.wall_right),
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

    groups = cfg.groups
    n_shots = len(parts) * repetitions * len(groups)
    ss = np.random.SeedSequence(seed)
    v0_ss, *shot_ss = ss.spawn(1 + n_shots)
    if cfg.v0_groups_m_s is None:
        v0s = np.random.default_rng(v0_ss).normal(cfg.v0_m_s, cfg.v0_std_m_s, size=n_shots)
    else:           # particle by particle, then group by group, then repetition
        loc = np.tile(np.repeat(np.asarray(groups, dtype=float), repetitions), len(parts))
        v0s = np.random.default_rng(v0_ss).normal(loc, cfg.v0_std_m_s)
    if cfg.diameter_tol_mm > 0:     # drawn once per bead (after the shots' streams: those stay as they were)
        scatter = np.random.default_rng(ss.spawn(1)[0]).uniform(-cfg.diameter_tol_mm, cfg.diameter_tol_mm,
                                                                 size=chain.n_beads)
        actual_mm = [round(d + x, 9) for d, x in zip(spec.diameters_mm, scatter)]
        chain = dataclasses.replace(spec, diameters_mm=actual_mm).to_sim()      # simulated; spec stays nominal
    if cfg.v0_resolution_m_s > 0:
        v0s = np.round(v0s / cfg.v0_resolution_m_s) * cfg.v0_resolution_m_s
        v0s = np.array([float(f"{v:.12g}") for v in v0s])
    if np.any(v0s <= 0):
        raise ValueError(f"synth: a drawn striker velocity is <= 0 ({v0s.min()!r} m/s); reduce v0_std_m_s")

    fs = cfg.sample_rate_hz
    n_pre, n = cfg.n_pre, cfg.n_samples
    margin = 0.3e-3 + 4.0 / fs
    span_true = cfg.pre_trigger_s + cfg.post_trigger_s + margin      # true time each shot may need
    # nominal time the fastest shot needs (a faster impact runs the same field faster)
    t_end_nom = span_true / sim.hertz_factors(max(cfg.v0_m_s, float(v0s.max())), cfg.v0_m_s).t
    nominal = _Response(chain, striker_r, cfg.v0_m_s, cfg, t_end_nom, parts)
    gain = cfg.trigger_peak_V / float(np.max(nominal.f_mean))        # V per N
    if cfg.v0_groups_m_s is not None:   # set on the fastest group (F ~ v0^(6/5)), so no group over-ranges
        gain /= sim.hertz_factors(max(max(cfg.groups), cfg.v0_m_s), cfg.v0_m_s).F
    sos = decoder_sos(cfg)
    cosa = math.cos(math.radians(cfg.angle_deg))
    N = cfg.oversample
    lsb = cfg.adc_lsb_V

    def adc(x):
        return quantize(x, bits=cfg.adc_bits, full_scale_V=cfg.adc_range_V, overrange=cfg.overrange)

    source = f"ldvkit synth {_version()} seed={ss.entropy}" + (f" case={case}" if case else "")
    shots, entries = [], []
    it = [(p, g, g * repetitions + r) for p in parts for g in range(len(groups)) for r in range(1, repetitions + 1)]
    cache = {}
    bar = None
    if progress:
        bar = tqdm(total=len(it), unit="shot", desc="synth", leave=False)
    for k, (p, group, rep) in enumerate(it):
        v0 = float(v0s[k])
        if cfg.rescaled:
            resp = nominal
        elif cfg.dissipation is None:
            resp = _Response(chain, striker_r, v0, cfg, span_true, parts)
        elif cfg.v0_std_m_s == 0:       # the shots of a group share their v0: one simulation serves them all
            if v0 not in cache:
                cache[v0] = _Response(chain, striker_r, v0, cfg, span_true, parts, ledger=False)
            resp = cache[v0]
        else:                           # one simulation per shot, splined at its own particle only
            resp = _Response(chain, striker_r, v0, cfg, span_true, [p], ledger=False)
        rng = np.random.default_rng(shot_ss[k])
        phase = float(rng.uniform(0.0, 1.0 / fs)) if cfg.clock_phase else 0.0
        t_cover = resp.t_end * sim.hertz_factors(v0, resp.v0).t      # true time simulated at this v0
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
        ia = resp.particles.index(p)
        jf0 = min(j_first, -1)
        nf = (j_last - jf0) * N + 1
        Tf = phase + (jf0 + np.arange(nf) / N) / fs
        vf = resp.velocity(ia, Tf, v0)
        inrec = Tf >= phase + j_first / fs
        peak = float(np.max(np.abs(vf[inrec]))) if inrec.any() else 0.0
        analog = vf * (cosa / cfg.scale_m_s_per_V)
        if sos is not None:
            analog = scipy.signal.sosfilt(sos, analog)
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
        if cfg.extended:
            entries[-1].update(v0_group=group, v0_nominal_m_s=groups[group])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()

    # truth: clean nominal velocities on the recorder's grid from the impact
    n_clean = n + 1
    t_clean = np.arange(n_clean) / fs
    v_clean = np.vstack([nominal.velocity(i, t_clean, cfg.v0_m_s) for i in range(len(parts))])
    delay = decoder_delay(cfg)
    conf = cfg.as_dict()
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
    if cfg.extended:
        truth.update(_dissipation_truth(cfg, spec, chain, striker_r, parts, span_true))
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


def _dissipation_truth(cfg, spec, chain, striker_r, parts, t_end):
    """truth.json's keys of a dissipative / multi-velocity / scattered-diameter run.

    ``dissipation`` (law, parameters, units, spec; null for none), ``v0_groups_m_s``, ``diameter_tol_mm``,
    ``nominal_diameters_mm`` (experiment.toml's) and ``diameters_mm`` (the simulated chain's), and
    ``leading_pulse_energy``: per group, the leading-pulse energy E/E0 over time of the simulated chain at the
    group's nominal v0 without and with the dissipation (:func:`ldvkit.analysis.leading_pulse_energy` on the
    measured particles, as the report computes it), and the dissipated work W/E0 at the end.
    """
    d = cfg.dissipation
    out = {"dissipation": None if d is None else {"law": d.law, "parameters": d.parameters, "units": d.units,
                                                  "spec": d.spec},
           "v0_groups_m_s": list(cfg.groups), "diameter_tol_mm": cfg.diameter_tol_mm,
           "nominal_diameters_mm": list(spec.diameters_mm),
           "diameters_mm": [round(float(r) * 2e3, 9) for r in chain.radii]}
    fs = cfg.sample_rate_hz
    lead = {"t_s": None, "n_particles": None, "particles": [parts[0], parts[-1]], "groups": []}
    consecutive = parts == list(range(parts[0], parts[-1] + 1))
    for v0 in cfg.groups:
        row = {"v0_m_s": v0}
        for key, kw in (("lossless", {}), ("dissipative", {"damping": cfg.damping, "dissipation": d})):
            res = sim.simulate(chain, t_end, striker=sim.Striker(velocity=v0, radius=striker_r),
                               dt=min(cfg.sim_dt_s, 1.0 / fs), method=cfg.sim_method, sample_rate=fs, **kw)
            if key == "dissipative" and res.dissipative:
                row["dissipated_fraction_at_end"] = _r7(res.dissipated_energy()[-1] / res.total_energy()[0])
                row["energy_error"] = _r7(res.energy_error())
            if not consecutive:
                row[key] = None
                continue
            smap = SurfaceMap.from_result(res, particles=parts)
            window = analysis.pulse_energy_particles(smap)
            try:
                en = analysis.leading_pulse_energy(smap, n_particles=window)
            except ValueError:              # too few particles for the window
                row[key] = None
                continue
            lead["t_s"] = [_r7(x) for x in en.t_s]
            lead["n_particles"] = int(en.n_particles)
            row[key] = [_r7(x) for x in np.asarray(en.mean)]
        lead["groups"].append(row)
    out["leading_pulse_energy"] = lead
    return out


def _crossing(f, a, b):
    """Root of f in [a, b] (f(a) < 0 <= f(b)) by Brent's method, s."""
    fa, fb = f(a), f(b)
    if fb == 0:
        return float(b)
    if fa >= 0:
        return float(a)
    return float(brentq(f, a, b, xtol=1e-13, rtol=1e-12))


def _scipy_version() -> str:
    return scipy.__version__


def _version() -> str:
    return __version__


