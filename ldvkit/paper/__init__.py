"""``ldvkit paper``: the study's figures and quantitative claims, regenerated in one command.

The study is Kim et al., *Nonlinear Low-to-High Frequency Energy Cascades in Diatomic Granular
Crystals* (main text and supplement).  :func:`run_paper` writes, into one output folder,

- ``paper.html``: one self-contained page, each figure beside what the paper says and the claims it checks;
- ``claims.json``: every claim ``{"id", "claim", "expected", "value", "pass"}`` (:data:`CLAIM_IDS`);
- ``figures/NAME.png`` for NAME in :data:`FIGURES`;
- ``data.h5``: the arrays behind every figure (layout in :mod:`ldvkit.paper.datafile`).

Modules: :mod:`.config` (sizes of the full and ``--quick`` runs), the tasks :mod:`.cases` (the
four chains), :mod:`.widths` (Fig. S8) and :mod:`.measured` (shot folders through the report's
stages), :mod:`.scan` (locating the anti-resonances), :mod:`.aliasing` (the supplement's
demonstrations), :mod:`.claims`, :mod:`.figures`, :mod:`.page`, :mod:`.datafile`, :mod:`.build`
(the orchestration, stage by stage). The scans' metrics live with the sweep's
(:func:`ldvkit.sweep.metrics.scan_metric`, :func:`ldvkit.sweep.metrics.striker_train_metric`).

Examples
--------
>>> from ldvkit.paper import run_paper                                    # doctest: +SKIP
>>> summary = run_paper("paper_out", quick=True, jobs=2)                  # doctest: +SKIP
>>> [c["id"] for c in summary["claims"] if not c["pass"]]                 # doctest: +SKIP
"""
from .build import OUTPUTS, default_measured, run_paper
from .claims import CLAIM_IDS, energy_at, evaluate
from .figures import FIGURES
from .config import PaperSettings, settings

__all__ = ["run_paper", "default_measured", "OUTPUTS", "CLAIM_IDS", "FIGURES", "evaluate", "energy_at",
           "PaperSettings", "settings"]
