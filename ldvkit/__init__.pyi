# The public names of ``ldvkit`` (read by lazy_loader.attach_stub in __init__.py, and by type checkers and IDEs):
# each loads on first use. Only within-package imports of the forms below belong here.
from . import align, analysis, defaults, experiment, fit, io, paper, plot, report, shot, stitch, surface, sweep, synth
from ._version import __version__
from .experiment import Experiment, read_experiment
from .io import read_folder, read_shot, write_shot
from .report.build import build_report, check_folder
from .shot import Shot, ShotMeta, ShotSet
from .surface import SurfaceMap
