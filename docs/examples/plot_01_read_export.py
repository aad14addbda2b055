"""
Read a scope export
===================

ldvkit reads its own CSV and the files real instruments write, detected by content, not by extension. Here one
bundled shot (``sample_data/R1``, a native ldvkit CSV) is written as a Tektronix 4/5/6-series CSV and as a
Keysight/Agilent CSV, then read back as any export from the lab would be: the format is recognised, the channels
keep the instrument's names and the samples are the same.
"""
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import ldvkit
from ldvkit import io

ROOT = Path(ldvkit.__file__).resolve().parents[1]
shot = io.read_shot(ROOT / "sample_data" / "R1" / "p05_r1.csv.gz")
print(shot)

# %%
# The same record as two instrument exports, read back
# ----------------------------------------------------
tmp = Path(tempfile.mkdtemp())
for fmt in ("tektronix", "keysight"):
    path = io.write_shot(shot, tmp / f"scope_{fmt}.csv", format=fmt)[0]
    print(f"{path.name}: detected as {io.detect_format(path)!r}")
    back = io.read_shot(path)
    print("   ", back)
    ldv = back.channel(list(back.channels)[0])
    print("    largest difference from the original LDV samples:", float(np.max(np.abs(ldv - shot.ldv))), "V")

# %%
# The two channels of the shot: the LDV (particle 5) and the piezo sensor bead that triggers the recorder.
fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
ax.plot(shot.time * 1e3, shot.ldv, lw=0.8, label=f"LDV ({shot.meta.ldv_channel})")
ax.plot(shot.time * 1e3, shot.channel(shot.meta.trigger_channel), lw=0.8,
        label=f"trigger ({shot.meta.trigger_channel})")
ax.set_xlabel("time on the recorder's axis (ms)")
ax.set_ylabel("signal (V)")
ax.legend()
