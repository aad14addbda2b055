# The public names of ``ldvkit.synth`` (read by lazy_loader.attach_stub in __init__.py, and by type checkers): each
# loads on first use. The acquisition model (sim, scipy) and the folder writer (ldvkit.io) stay unloaded until
# used: the CLI builds every sub-parser at start-up and `ldvkit synth`'s reads SynthConfig's defaults.
from .acquisition import generate, rescaled_velocity
from .config import FORMATS, TRUTH_FILE, TRUTH_VERSION, SynthConfig, SynthRun, decoder_delay, decoder_sos, quantize
from .folder import make_folder, write_folder
