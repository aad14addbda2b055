"""Benchmark: ldvkit.read_folder vs bare pandas.read_csv on the same 200 native shot files.

Writes 200 native shots (2,000 samples, 3 columns, 12-bit-quantized voltages like ``ldvkit synth``
writes) to a temporary folder, then times, side by side and best of several runs:

* ``read_folder`` (detection, header parsing, validation, metadata, Shot objects), and
* ``pandas.read_csv(path, comment="#")`` on each file (the bare numeric parse).

Prints both times and their ratio (target: read_folder <= 2x bare pandas).

``--binary``: on the real binary samples of ``../shared/instrument_samples`` (Rigol, Keysight, LeCroy,
Tektronix .wfm, UFF58), times ``ldvkit.io.read_records`` (detection, the library parse, the checks, the
t0 + k dt axis, one Shot per record) against the bare library call it wraps (``RigolWFM.wfm.Wfm.from_file``,
``pyuff.UFF(p).read_sets()``), interleaved, and prints the ratio per file.

Usage: ``python benchmarks/bench_io.py [--shots 200] [--samples 2000] [--repeat 5] [--gz] [--binary]``
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import ldvkit
from ldvkit import Shot

EXPERIMENT = """[chain]
material = "chrome_steel"
heavy_diameter_mm = 19.05
light_diameter_mm = 15.978
n_beads = 34
[striker]
diameter_mm = 19.05
"""


def write_folder(folder: Path, n_shots: int, n: int, gz: bool) -> list[Path]:
    rng = np.random.default_rng(0)
    q = 20.0 / 4096
    (folder / "experiment.toml").write_text(EXPERIMENT)
    paths = []
    for k in range(n_shots):
        t = -2e-4 + rng.uniform(0, 1e-6) + np.arange(n) * 1e-6
        ldv = np.round((0.5 * np.sin(2e4 * t) + rng.normal(0, 0.003, n)) / q) * q
        trig = np.round((4 * np.exp(-((t - 1e-5) / 2e-5) ** 2) + rng.normal(0, 0.005, n)) / q) * q
        s = Shot(t, {"ldv": ldv, "trigger": trig}, meta=dict(
            particle=k // 5 + 1, repetition=k % 5 + 1, angle_deg=45.0, scale_m_s_per_V=0.125,
            striker_velocity_m_s=0.94 + rng.normal(0, 0.017), ldv_channel="ldv", trigger_channel="trigger"))
        paths += ldvkit.write_shot(s, folder / f"p{k // 5 + 1:02d}" / f"r{k % 5 + 1}.csv{'.gz' if gz else ''}")
    return paths


def best_interleaved(fs, repeat):
    """Best time of each function, running them alternately so machine load affects both alike."""
    times = [[] for _ in fs]
    for _ in range(repeat):
        for k, f in enumerate(fs):
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return [min(t) for t in times]


SAMPLES = Path(__file__).resolve().parents[1] / ".." / "shared" / "instrument_samples"
BINARY = ("rigol_DS1102E-D.wfm", "keysight_agilent_1.bin", "lecroy_4.trc", "lecroy_3_sequence.trc",
          "tek_mso64_analog_waveform.wfm", "uff58_mic_ascii.uff", "uff58_binary8byte.uff")


def bench_binary(repeat: int) -> None:
    """ldvkit.io.read_records vs the bare library parse, per real binary sample."""
    import contextlib
    import io

    import pyuff
    import RigolWFM.wfm

    from ldvkit.io import read_records

    def bare(p):
        if p.suffix == ".uff":
            return pyuff.UFF(str(p)).read_sets()
        with contextlib.redirect_stderr(io.StringIO()):
            return RigolWFM.wfm.Wfm.from_file(str(p))

    print(f"binary samples, best of {repeat} (interleaved): bare library parse vs ldvkit.io.read_records")
    for name in BINARY:
        p = (SAMPLES / name).resolve()
        if not p.is_file():
            print(f"{name}: not present, skipped")
            continue
        t_lib, t_ldv = best_interleaved([lambda: bare(p), lambda: read_records(p)], repeat)
        n = len(read_records(p))
        print(f"{name:32s} {p.stat().st_size / 1e3:8.1f} kB  {n:3d} record(s)  library {t_lib * 1e3:8.2f} ms  "
              f"ldvkit {t_ldv * 1e3:8.2f} ms  ratio {t_ldv / t_lib:5.2f}x")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shots", type=int, default=200)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--gz", action="store_true", help="gzip the files (.csv.gz)")
    ap.add_argument("--binary", action="store_true", help="time the binary readers on the real samples instead")
    args = ap.parse_args(argv)
    if args.binary:
        bench_binary(args.repeat)
        return
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = write_folder(folder, args.shots, args.samples, args.gz)
        ss = ldvkit.read_folder(folder)
        if len(ss) != args.shots or ss.errors:
            raise RuntimeError(f"read_folder read {len(ss)} of {args.shots} shots; errors {ss.errors[:3]}")
        t_pd, t_rf = best_interleaved([lambda: [pd.read_csv(p, comment="#").to_numpy() for p in paths],
                                       lambda: ldvkit.read_folder(folder)], args.repeat)
    kind = "gzipped " if args.gz else ""
    print(f"{args.shots} {kind}native shots x {args.samples} samples x 3 columns, best of {args.repeat} (interleaved)")
    print(f"pandas.read_csv (bare) : {t_pd * 1e3:8.1f} ms  ({t_pd / args.shots * 1e3:.2f} ms/shot)")
    print(f"ldvkit.read_folder     : {t_rf * 1e3:8.1f} ms  ({t_rf / args.shots * 1e3:.2f} ms/shot)")
    print(f"ratio read_folder / pandas: {t_rf / t_pd:.2f}x (target <= 2x)")


if __name__ == "__main__":
    main()
