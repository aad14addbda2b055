"""Run settings of ``ldvkit paper``: the full reproduction and the ``--quick`` look.

Every number that sizes a run lives here, so the page and ``claims.json`` can say exactly what
was computed.  :func:`settings` returns the full or the quick set.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..defaults import N_BEADS, PAPER_SAMPLE_RATE_HZ, DT_S, METHOD

__all__ = ["PaperSettings", "settings", "CASES", "AR_LITERATURE", "R_LITERATURE", "AR_REFERENCE", "SCAN_METHOD",
           "SCAN_DT_S"]

#: The paper's four chains (supplement table I).
CASES = ("AR1", "R1", "AR2", "R2")

#: Literature anti-resonant mass ratios (DESIGN.md; Jayaprakash et al.) and resonances.
AR_LITERATURE = (1.0, 0.3428, 0.1548, 0.0901)
R_LITERATURE = (0.59, 0.24)

#: The issue's independent high-precision AR2..AR8 (fraction of energy kept over the chain).
AR_REFERENCE = (0.34285, 0.15475, 0.09013, 0.06150, 0.04536, 0.03448, 0.02711)


#: Integrator and step of the mass-ratio scan and the width chains: RKN4 at 1.25e-7 s (the four chains use
#: RK4 at :data:`ldvkit.defaults.DT_S`, the paper's, for their energy claim).
SCAN_METHOD, SCAN_DT_S = "rkn4", 1.25e-7


@dataclass(frozen=True)
class PaperSettings:
    """How large each computation of the reproduction is.

    Attributes
    ----------
    quick : bool
    n_beads, t_end_s : int, float (s)
        The numerical chains of Figs. 2-4 (paper: 300 beads, 20 ms).
    method, dt_s : str, float (s)
        Their integrator and step (paper: classical RK4 at 1e-7 s).
    sample_rate_hz : float, Hz
        Stored samples of those runs (2 us apart: a pulse takes ~25 us per particle; spectra to 250 kHz; the
        leading-pulse energy differs from a 1 MHz sampling by < 1e-3 E0).
    shown_particles : int
        Particles drawn in the surface maps and spectra (paper Fig. 2: ~150).
    energy_range : (int, int)
        Particles over which the energy claims are judged (paper: 20..280).
    scan_points, scan_range : int, (float, float)
        Coarse mass-ratio scan: log-spaced points over this range.
    scan_refine : tuple of int
        New points per extremum in each refinement round.
    scan_min_refined : float
        Extrema below this mass ratio are not refined (quick mode only).
    scan_beads, scan_t_end_s, scan_particles, scan_window : int, float, (int, int), int
        The scan's chain, duration, the two particles of E_lead(P2)/E_lead(P1), and the energy window.
    scan_sample_rate_hz : float, Hz
        Stored samples of the scan's runs (RKN4 at 1.25e-7 s).
    striker_ratios : tuple of float
        M0/M of the striker scan (supplement Fig. 7).
    striker_beads, striker_t_end_s : int, float
        Its chain and duration; the measuring contact is between beads ``c = striker_beads // 3`` and
        ``c + 1`` (:func:`ldvkit.sweep.metrics.striker_train_metric`).
    striker_sample_rate_hz : float, Hz
        Stored samples of those runs (peaks refined by a parabola).
    width_beads, width_particles : int, (int, int)
        Chains of the solitary-wave widths at AR1..AR8 and the particles whose frames are counted.
    width_n_ar : int
        How many anti-resonances (AR1..ARn) get a width.
    synth_beads, synth_repetitions, synth_n_ar, synth_particles : int, int, int, (int, int)
        Synthetic experiments of the widths: chain length, repetitions, AR1..ARn, frames counted.
    """

    quick: bool = False
    n_beads: int = N_BEADS
    t_end_s: float = 20e-3
    method: str = METHOD
    dt_s: float = DT_S
    sample_rate_hz: float = PAPER_SAMPLE_RATE_HZ
    shown_particles: int = 150
    energy_range: tuple = (20, 280)
    scan_points: int = 100
    scan_range: tuple = (0.02, 1.0)
    scan_refine: tuple = (6, 4)
    scan_min_refined: float = 0.0
    scan_beads: int = 136
    scan_t_end_s: float = 4.0e-3
    scan_particles: tuple = (40, 120)
    scan_window: int = 11
    scan_sample_rate_hz: float = 250e3
    striker_ratios: tuple = (0.17, 0.25, 0.34, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    striker_beads: int = N_BEADS
    striker_t_end_s: float = 16e-3
    striker_sample_rate_hz: float = PAPER_SAMPLE_RATE_HZ
    width_beads: int = 200
    width_particles: tuple = (80, 170)
    width_n_ar: int = 8
    synth_beads: int = 40
    synth_repetitions: int = 3
    synth_n_ar: int = 8
    synth_particles: tuple = (10, 32)
    measured_cases: tuple = field(default=CASES)

    def as_dict(self) -> dict:
        """Plain dict (JSON-ready) of every setting."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def settings(quick: bool = False) -> PaperSettings:
    """The full reproduction (default) or the ``--quick`` one.

    ``--quick`` differs in size only, never in method: 150-bead, 8 ms chains (claims judged over
    particles 20..140), a 28-point scan over 0.08..1 refined once around AR1..AR4 and R1, R2,
    five striker masses on 150 beads, widths at AR1..AR4 and synthetic experiments at AR1 and
    AR2 only.  Claims a quick run cannot reach (AR5..AR8) are reported as not reproduced.
    """
    if not quick:
        return PaperSettings()
    return PaperSettings(
        quick=True, n_beads=150, t_end_s=8e-3, shown_particles=150, energy_range=(20, 140),
        scan_points=28, scan_range=(0.08, 1.0), scan_refine=(4,), scan_min_refined=0.08,
        striker_ratios=(0.17, 0.5, 1.0, 2.0, 4.0), striker_beads=150, striker_t_end_s=8e-3,
        width_beads=120, width_particles=(50, 100), width_n_ar=4,
        synth_beads=30, synth_repetitions=2, synth_n_ar=2, synth_particles=(8, 24))
