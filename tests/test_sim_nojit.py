"""Run the numba kernels as plain Python (NUMBA_DISABLE_JIT=1) on tiny chains, for coverage and
to check that the compiled code computes the same numbers."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import sim

LAWS_SRC = """LAWS = {"kk": sim.Dissipation("kuwabara-kono", A=1e-6),
        "power": sim.Dissipation("power", gamma=5.0, p=1.75),
        "hyst-drag": sim.Dissipation("hysteretic", eps=0.8, drag_tau=1e-4)}"""
SCRIPT = r"""
import json, sys, numpy as np, sim
""" + LAWS_SRC + r"""
out = {}
chain = sim.paper_chain("R2", 3)
for m in ("rk4", "rkn4", "verlet"):
    r = sim.simulate(chain, 3e-5, method=m, dt=1e-7, sample_rate=1e6)
    out[m] = [r.v.tolist(), r.striker_v.tolist(), r.total_energy().tolist()]
r = sim.simulate(chain, 3e-5, damping=2.0)
out["damped"] = [r.v.tolist(), r.striker_v.tolist(), r.total_energy().tolist()]
for name, law in LAWS.items():
    r = sim.simulate(chain, 3e-5, dissipation=law)
    out[name] = [r.v.tolist(), r.striker_v.tolist(), r.dissipated_energy().tolist()]
wc = sim.Chain([9.525e-3] * 3, wall_left=True, wall_right=False)
r = sim.simulate(wc, 2e-5, striker=None, initial_velocity=[-0.1, 0.0, 0.0], precompression=1.0)
out["pre"] = [r.v.tolist(), [], r.total_energy().tolist()]
json.dump(out, sys.stdout)
"""


def _jit_reference():
    out = {}
    chain = sim.paper_chain("R2", 3)
    for m in ("rk4", "rkn4", "verlet"):
        r = sim.simulate(chain, 3e-5, method=m, dt=1e-7, sample_rate=1e6)
        out[m] = [r.v, r.striker_v, r.total_energy()]
    r = sim.simulate(chain, 3e-5, damping=2.0)
    out["damped"] = [r.v, r.striker_v, r.total_energy()]
    ns = {"sim": sim}
    exec(LAWS_SRC, ns)
    for name, law in ns["LAWS"].items():
        r = sim.simulate(chain, 3e-5, dissipation=law)
        out[name] = [r.v, r.striker_v, r.dissipated_energy()]
    wc = sim.Chain([9.525e-3] * 3, wall_left=True, wall_right=False)
    r = sim.simulate(wc, 2e-5, striker=None, initial_velocity=[-0.1, 0.0, 0.0], precompression=1.0)
    out["pre"] = [r.v, np.zeros(0), r.total_energy()]
    return out


@pytest.mark.nojit
def test_kernels_without_jit_match_compiled():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                          timeout=300, check=True)
    got = json.loads(proc.stdout)
    ref = _jit_reference()
    for key, (v, sv, e) in ref.items():
        np.testing.assert_allclose(np.array(got[key][0]), v, rtol=1e-12, atol=1e-15, err_msg=key)
        np.testing.assert_allclose(np.array(got[key][1]), sv, rtol=1e-12, atol=1e-15, err_msg=key)
        np.testing.assert_allclose(np.array(got[key][2]), e, rtol=1e-12, err_msg=key)
    assert np.abs(ref["rk4"][0]).max() > 0.1  # the pulse went through
