"""``ldvkit synth``: write a synthetic LDV shot folder (with truth.json) for a paper chain."""
from __future__ import annotations

import argparse
import json
import sys

from ..synth.config import FORMATS, SynthConfig     # light: numpy only (the acquisition model loads on run)

#: SynthConfig's defaults, read once: the options below take them from here (written once, in SynthConfig)
_D = SynthConfig()


def _particles(text):
    """``"1-5,8,10-12"`` -> [1, 2, 3, 4, 5, 8, 10, 11, 12]."""
    out = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                a, b = int(a), int(b)
                if b < a:
                    raise ValueError
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected particle numbers like '1-5,8,10-12'") from None
    if not out:
        raise argparse.ArgumentTypeError(f"{text!r}: no particle numbers")
    return out


def _velocities(text):
    """``"0.94"`` -> [0.94]; ``"0.47,0.94,1.88"`` -> three nominal velocity groups (m/s)."""
    try:
        out = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected velocities in m/s like '0.94' or '0.47,0.94,1.88'") \
            from None
    if not out or any(not v > 0 for v in out):
        raise argparse.ArgumentTypeError(f"{text!r}: expected velocities > 0 (m/s)")
    return out


def add_parser(subparsers):
    """Register ``synth`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "synth",
        help="generate a synthetic shot folder (LDV at 45 deg, piezo trigger, noise, ADC) with truth.json",
        description="Simulate a paper chain and write the shots an LDV run would record: one per measured "
                    "particle and repetition, striker velocity drawn around the nominal, decoder low-pass, "
                    "noise, 12-bit ADC, trigger on the sensor bead, random clock phase. truth.json beside the "
                    "shots says what an analysis should recover. Defaults as in DESIGN.md.")
    p.add_argument("--case", default="R1", help="paper chain: AR1, R1, AR2 or R2 (default R1)")
    p.add_argument("--beads", type=int, default=None,
                   help="number of beads (default: the paper's experimental chain, 32/34/38/39)")
    p.add_argument("--particles", type=_particles, default=None,
                   help="measured particles, e.g. '1-10,15' (default: every bead)")
    p.add_argument("--repetitions", type=int, default=5, help="shots per particle (default 5)")
    p.add_argument("-o", "--out", required=True, help="output folder (must not exist or be empty)")
    p.add_argument("--format", default="native", choices=FORMATS,
                   help="shot file format (default native); tektronix-tds writes one file per channel (joined "
                        "with '+' in shots.csv), keysight-bin (.bin) and uff58 (.uff) are binary, to rehearse "
                        "those readers")
    p.add_argument("--gzip", action="store_true", help="gzip the shot files (.csv.gz, deterministic)")
    p.add_argument("--seed", type=int, default=None, help="random seed (same seed -> identical files)")
    p.add_argument("--v0", type=_velocities, default=_D.v0_m_s,
                   help=f"nominal striker velocity, m/s (default {_D.v0_m_s:g}); several ('0.47,0.94,1.88'): one "
                        "group of --repetitions shots per particle at each, in one folder (experiment.toml's "
                        "nominal is the first)")
    p.add_argument("--v0-std", type=float, default=_D.v0_std_m_s,
                   help=f"striker velocity scatter, m/s (default {_D.v0_std_m_s:g})")
    p.add_argument("--noise", type=float, default=_D.ldv_noise,
                   help=f"LDV noise std as a fraction of the particle's peak velocity (default {_D.ldv_noise:g})")
    p.add_argument("--trigger-noise", type=float, default=_D.trigger_noise_V,
                   help=f"trigger noise std, V (default {_D.trigger_noise_V:g})")
    p.add_argument("--trigger-level", type=float, default=_D.trigger_level_V,
                   help=f"trigger level, V (default {_D.trigger_level_V:g})")
    p.add_argument("--angle", type=float, default=_D.angle_deg,
                   help=f"LDV angle to the chain axis, deg (default {_D.angle_deg:g})")
    p.add_argument("--scale", type=float, default=_D.scale_m_s_per_V,
                   help=f"decoder scale, (m/s)/V (default {_D.scale_m_s_per_V:g})")
    p.add_argument("--lowpass", type=float, default=_D.lowpass_hz,
                   help=f"decoder low-pass cut-off, Hz; 0 for none (default {_D.lowpass_hz:g})")
    p.add_argument("--sample-rate", type=float, default=_D.sample_rate_hz,
                   help=f"recorder sample rate, Hz (default {_D.sample_rate_hz:g})")
    p.add_argument("--pre-trigger", type=float, default=_D.pre_trigger_s,
                   help=f"pre-trigger record, s (default {_D.pre_trigger_s:g})")
    p.add_argument("--post-trigger", type=float, default=_D.post_trigger_s,
                   help=f"post-trigger record, s (default {_D.post_trigger_s:g})")
    p.add_argument("--damping", type=float, default=None,
                   help="dashpot on every contact, N s/m (default off; one simulation per shot)")
    p.add_argument("--dissipation", default=None, metavar="LAW:NAME=VALUE[,...]",
                   help="dissipative contact law on every contact, e.g. 'kuwabara-kono:A=1.05e-7', 'dashpot:c=4.4', "
                        "'hunt-crossley:alpha=0.01', 'power:gamma=5.2,p=1.75', 'hysteretic:eps=0.98' (sim.LAWS); "
                        "each shot is then simulated at its own v0, and truth.json gets the law and the lossless "
                        "and dissipative leading-pulse energies")
    p.add_argument("--drag-tau", type=float, default=None, metavar="S",
                   help="on-site drag -m v / tau on every bead, tau in s (with or without --dissipation)")
    p.add_argument("--diameter-tol-mm", type=float, default=0.0, metavar="MM",
                   help="per-bead diameter scatter, uniform within +- MM, fixed per bead (default 0: none)")
    p.add_argument("--digits", type=int, default=None,
                   help="native: significant digits (default: fewest keeping time exact and ADC codes)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing folder written by ldvkit synth (never anything else)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    return p


def run(args) -> int:
    """Generate and write the folder described by ``args``; returns the exit code."""
    from ..synth import make_folder      # lazy: the simulator and the writers load only when synth runs

    quiet = bool(getattr(args, "quiet", False))
    v0 = args.v0 if isinstance(args.v0, list) else [float(args.v0)]
    extra = {}
    if len(v0) > 1:
        extra["v0_groups_m_s"] = tuple(v0)
    text = getattr(args, "dissipation", None)
    drag = getattr(args, "drag_tau", None)
    if text is not None or drag is not None:
        import sim      # lazy: the CLI's start-up loads no sim (tests/test_import_contracts.py)
        try:
            extra["dissipation"] = sim.Dissipation.parse(text or "none", drag_tau=drag)
        except ValueError as e:
            print(f"ldvkit synth: --dissipation/--drag-tau: {e}", file=sys.stderr)
            return 2
    if getattr(args, "diameter_tol_mm", 0.0):
        extra["diameter_tol_mm"] = args.diameter_tol_mm
    cfg = SynthConfig(v0_m_s=v0[0], v0_std_m_s=args.v0_std, ldv_noise=args.noise,
                      trigger_noise_V=args.trigger_noise, trigger_level_V=args.trigger_level,
                      angle_deg=args.angle, scale_m_s_per_V=args.scale,
                      lowpass_hz=args.lowpass if args.lowpass else None, sample_rate_hz=args.sample_rate,
                      pre_trigger_s=args.pre_trigger, post_trigger_s=args.post_trigger, damping=args.damping,
                      **extra)
    folder = make_folder(args.case, args.out, repetitions=args.repetitions, particles=args.particles, config=cfg,
                         seed=args.seed, n_beads=args.beads, format=args.format, gzip=args.gzip,
                         digits="auto" if args.digits is None else args.digits, force=args.force,
                         progress=(not quiet) and sys.stderr.isatty())
    if not quiet:
        truth = json.loads((folder / "truth.json").read_text(encoding="utf-8"))
        groups = f" x {len(v0)} v0 groups" if len(v0) > 1 else ""
        law = f", {cfg.dissipation.describe()}" if cfg.dissipation is not None else ""
        print(f"{args.case}: {len(truth['shots'])} shots ({len(truth['config']['particles'])} particles x "
              f"{args.repetitions} repetitions{groups}){law}, {args.format}{' gzip' if args.gzip else ''}, "
              f"seed {truth['seed']} -> {folder}")
    return 0
