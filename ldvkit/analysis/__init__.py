"""Analysis of surface maps: frequency/wavenumber spectra, per-particle and leading-pulse energy, pulse waves.

Every function works on a :class:`ldvkit.SurfaceMap` (experimental or simulated, see
``SurfaceMap.from_result``) and, where natural, on plain arrays with time on ``axis=-1``.
FFTs go through :mod:`scipy.fft` with pyFFTW as a scoped backend (:func:`fft_backend`).
"""
from ._errors import AnalysisError
from ._fft import fft_backend, release_plans
from ._passage import ARRIVAL, ARRIVAL_RULES, FirstPassage, arrival_speed, first_passage, parabolic_vertex
from ._tracking import leading_peak, noise_sigma
from .energy import (N_PARTICLES, N_PARTICLES_R1, EnergyCurve, EnergyPoint, contact_forces, quote_energy, displacement, leading_pulse_energy,
                     particle_energy, pulse_energy_at, pulse_energy_particles)
from .spectra import (MODES, SCALINGS, FrequencyMap, WavenumberMap, WavenumberReading, frequency_map,
                      frequency_spectrum, true_wavenumbers, wavenumber_map, wavenumber_spectrum)
from .waves import (PulseSpeed, PulseTrack, SpeedForceFit, WidthResult, fit_speed_force, nesterenko_speed,
                    pulse_speed, solitary_wave_width, speed_force_relation, track_pulse)

__all__ = [
    "fft_backend", "release_plans", "AnalysisError",
    # spectra
    "frequency_spectrum", "frequency_map", "wavenumber_spectrum", "wavenumber_map", "true_wavenumbers",
    "WavenumberReading", "FrequencyMap", "WavenumberMap", "SCALINGS", "MODES",
    # energy
    "displacement", "contact_forces", "particle_energy", "leading_pulse_energy", "EnergyCurve", "EnergyPoint",
    "quote_energy",
    "pulse_energy_particles", "pulse_energy_at", "N_PARTICLES", "N_PARTICLES_R1",
    # waves
    "leading_peak", "noise_sigma", "first_passage", "FirstPassage", "parabolic_vertex", "arrival_speed", "ARRIVAL",
    "ARRIVAL_RULES", "track_pulse", "PulseTrack", "pulse_speed", "PulseSpeed",
    "fit_speed_force", "speed_force_relation", "SpeedForceFit", "nesterenko_speed",
    "solitary_wave_width", "WidthResult",
]
