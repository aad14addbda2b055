"""sim: a Hertzian granular-chain simulator (heavy/light chains struck at one end, SI units).

Public API::

    chain = sim.paper_chain("R1", n_beads=300)
    res = sim.simulate(chain, t_end=20e-3, striker=sim.Striker(velocity=0.94))
    res.t, res.u, res.v, res.forces(), res.total_energy(), res.energy_error(), res.rescale(v1)
    res.save("r1.h5"); sim.load_result("r1.h5")

``sim`` never imports ``ldvkit``. Numba kernels live in the private module ``sim._kernels``.
"""

from .chain import CHROME_STEEL, MATERIALS, PAPER_CASES, Chain, Material, diatomic_chain, hertz_beta, paper_chain
from .result import FORMAT_VERSION, Result, Striker, load_result
from .scaling import HertzFactors, hertz_factors
from .simulate import DT_FRACTION, METHODS, contact_time, simulate, warmup

__all__ = [
    "Material",
    "CHROME_STEEL",
    "MATERIALS",
    "Chain",
    "PAPER_CASES",
    "paper_chain",
    "diatomic_chain",
    "hertz_beta",
    "Striker",
    "Result",
    "load_result",
    "FORMAT_VERSION",
    "simulate",
    "warmup",
    "contact_time",
    "METHODS",
    "DT_FRACTION",
    "HertzFactors",
    "hertz_factors",
]
