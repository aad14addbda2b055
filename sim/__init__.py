"""sim: a Hertzian granular-chain simulator (heavy/light chains struck at one end, SI units).

Public API::

    chain = sim.paper_chain("R1", n_beads=300)
    res = sim.simulate(chain, t_end=20e-3, striker=sim.Striker(velocity=0.94))
    res.t, res.u, res.v, res.forces(), res.total_energy(), res.energy_error(), res.rescale(v1)
    res.save("r1.h5"); sim.load_result("r1.h5")
    lossy = sim.simulate(chain, 20e-3, dissipation=sim.Dissipation("kuwabara-kono", A=1e-7, drag_tau=0.02))
    lossy.dissipated_energy(), sim.restitution(sim.Dissipation("dashpot", c=6.0), 0.94, r1=9.525e-3, r2=9.525e-3)

``sim`` never imports ``ldvkit``. Numba kernels live in the private module ``sim._kernels``.
"""

from .chain import CHROME_STEEL, MATERIALS, PAPER_CASES, Chain, Material, diatomic_chain, hertz_beta, paper_chain
from .dissipation import LAWS, Dissipation, restitution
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
    "Dissipation",
    "LAWS",
    "restitution",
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
