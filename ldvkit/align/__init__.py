"""Impact-moment detection on the trigger channel, alignment of shots to the impact, velocity conversion.

Every shot of an LDV experiment measures one particle; the wave field is rebuilt by putting t = 0 of
every shot at the striker's impact and stacking the particles (:mod:`ldvkit.stitch`).  This module

1. finds the impact moment on each shot's own time axis from the trigger (sensor bead) channel
   (:func:`find_impact`): by default a fit of the Hertzian contact onset, force rising as
   ``(t - t0)^{3/2}``; the plain threshold crossing is offered too;
2. converts the LDV channel to particle velocity (decoder scale, then the beam-angle cosine
   correction; :func:`to_velocity`) and removes the pre-impact baseline (:func:`remove_baseline`);
3. shifts each shot onto a common time grid with t = 0 at its impact, removing the decoder delay
   (``[ldv] delay_s``), by band-limited interpolation (:func:`resample`, :func:`align_shot`);
4. checks quality with reasons (:func:`process`): no impact found, saturated LDV, trigger at the
   record's edge, short records, alignment disagreeing with the repetitions of the same particle
   (cross-correlation of the signal span, :func:`xcorr_lag`), duplicates, particles missing.
   Rejected shots stay listed with their reason (:class:`~ldvkit.records.ShotRecord`).

The package, one idea per module (imports point down the list):

* :mod:`ldvkit.align.bandlimited`: band-limited resampling (:func:`resample`) and cross-correlation
  (:func:`xcorr_lag`) on plain arrays; the kernel is described there;
* :mod:`ldvkit.align.impact`: impact detection (:func:`find_impact`, :class:`ImpactEstimate`);
* :mod:`ldvkit.align.convert`: one shot's conversion to velocity and alignment
  (:func:`to_velocity`, :func:`remove_baseline`, :func:`align_shot`, :func:`hertz_scales`);
* :mod:`ldvkit.align.v0`: the striker velocity of shots that do not state it, from their trigger peaks;
* :mod:`ldvkit.align.processed`: the processed-set type (:class:`Processed`, :class:`AlignedShot`,
  :class:`WindowChoice`);
* :mod:`ldvkit.align.memory`: memory handling (the conversion recipe instead of a converted copy, the
  buffer of the kept samples of released shots, the part of a record a window keeps);
* :mod:`ldvkit.align.shot_checks`: one shot's first stage and the per-shot checks (reasons and flags);
* :mod:`ldvkit.align.window`: the common time-window rule and grid;
* :mod:`ldvkit.align.repetitions`: the cross-check of each particle's repetitions;
* :mod:`ldvkit.align.pipeline`: the pipeline itself (:func:`process`, its stages; :class:`ReadPass`, its
  first stage run while a folder is read, each file read once).

Every name is importable from ``ldvkit.align``.
"""
from __future__ import annotations

from .._deprecation import module_getattr
from ..records import FlagCode, ReasonCode, ShotRecord
from .bandlimited import HALF_WIDTH, INTERPOLATION, KAISER_BETA, resample, xcorr_lag
from .convert import align_shot, aligned_trace, hertz_scales, remove_baseline, to_velocity
from .impact import EDGE_REASON, HERTZ_TERMS, METHODS, ImpactEstimate, find_impact
from .pipeline import ReadPass, process
from .processed import AlignedShot, Processed, WindowChoice
from .window import LEGACY_WINDOW, SHORT_FLAG_FRACTION, SHORT_RECORD_FRACTION, WINDOW_RULES

__all__ = ["ImpactEstimate", "Processed", "AlignedShot", "WindowChoice", "ShotRecord", "ReasonCode", "FlagCode",
           "find_impact", "to_velocity", "remove_baseline", "resample", "align_shot", "aligned_trace",
           "hertz_scales", "xcorr_lag", "process", "ReadPass", "HERTZ_TERMS", "METHODS",
           "LEGACY_WINDOW", "WINDOW_RULES", "SHORT_RECORD_FRACTION", "SHORT_FLAG_FRACTION", "EDGE_REASON",
           "HALF_WIDTH", "KAISER_BETA", "INTERPOLATION"]

# DEFAULT_WINDOW was the fixed -0.1..1.5 ms window's name while it was the default (issue 9 ended that)
__getattr__ = module_getattr(__name__, {"DEFAULT_WINDOW": ("ldvkit.align.LEGACY_WINDOW", lambda: LEGACY_WINDOW)})
