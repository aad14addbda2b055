"""Synthetic experiment: simulated chain motion turned into the shots an LDV run would record.

The package has three modules, one idea each: :mod:`~ldvkit.synth.config` (:class:`SynthConfig`,
the ADC and decoder building blocks), :mod:`~ldvkit.synth.acquisition` (the acquisition model:
:func:`generate`, shots in memory; it never imports :mod:`ldvkit.io`) and
:mod:`~ldvkit.synth.folder` (:func:`write_folder`, :func:`make_folder`: the shot files, manifest,
experiment.toml and truth.json). ``from ldvkit.synth import X`` works for every public name.

For every measured particle and repetition, :func:`generate` draws a striker velocity around the
nominal, takes the particle's velocity and the sensor bead's contact forces from the bundled
simulator :mod:`sim`, and passes them through a model of the acquisition chain:

1. **Chain response.** Without damping ONE simulation per chain serves every shot, through the exact
   Hertz rescaling (``s = v0 / v_nom``: ``t -> t s^(-1/5)``, ``v -> v s``, ``F -> F s^(6/5)``; DESIGN.md).
   With ``damping`` or ``dissipation`` (or ``hertz_rescale=False``) each shot's impact velocity is simulated on
   its own.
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

Only with ``dissipation``, ``v0_groups_m_s`` or ``diameter_tol_mm`` (:class:`SynthConfig`; without them the keys
below are absent and the output is what it always was, byte for byte): each shot gains ``v0_group`` (0-based) and
``v0_nominal_m_s``; and

``dissipation``
    ``{"law", "parameters", "units", "spec"}`` of the :class:`sim.Dissipation` (null without one).
``v0_groups_m_s``, ``diameter_tol_mm``, ``nominal_diameters_mm``, ``diameters_mm``
    The nominal velocity of each group; the diameter tolerance; experiment.toml's diameters and the simulated
    (scattered, fixed per bead) ones, mm.
``leading_pulse_energy``
    ``t_s``, ``n_particles``, ``particles`` (first, last) and per group ``{"v0_m_s", "lossless", "dissipative",
    "dissipated_fraction_at_end", "energy_error"}``: the simulated chain's leading-pulse energy E/E0 over time at the
    group's nominal v0 without and with the dissipation, as ``ldvkit report`` computes it on the measured particles
    (null when they are not consecutive), W/E0 at the end and the ledger error of the dissipative run.

With a dissipation every shot is simulated at its own v0 (no rescaling; shots of one v0 share a simulation); the
groups' shots follow each other per particle with repetition numbers running on; the trigger gain is set on the
fastest group so that none over-ranges.

Examples
--------
>>> from ldvkit import synth
>>> run = synth.generate("R1", repetitions=2, particles=[1, 5], seed=7)   # doctest: +SKIP
>>> shot = run.shots[0]; shot.n_samples, shot.time[200]                   # doctest: +SKIP
(2000, 0.0)
>>> synth.write_folder(run, "r1_synth", format="native", gzip=True)       # doctest: +SKIP
"""
from __future__ import annotations

import lazy_loader as _lazy

# every public name loads on first use (the names are in __init__.pyi), as for the ldvkit package itself
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
