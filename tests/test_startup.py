"""What the commands import before they work (issue 21, item 1): no timing here (timings live in
``benchmarks/bench_cli.py``), only which heavy modules a fresh interpreter has loaded after each entry point.

Each check runs in a new interpreter (``sys.modules`` of this test process holds everything already).
"""
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Modules the startup paths must not load (each costs 0.1-1 s): they belong to one path only.
HEAVY = ("scipy.signal", "scipy.stats", "scipy.optimize", "matplotlib", "h5py", "numba", "pyfftw", "dask",
         "pandas")


def _loaded_after(code):
    """Run `code` in a fresh interpreter; return the HEAVY modules (and their sub-modules) it left loaded."""
    probe = (f"{code}\nimport json, sys\n"
             f"heavy = {HEAVY!r}\n"
             "print('\\n' + json.dumps(sorted({h for h in heavy for m in sys.modules "
             "if m == h or m.startswith(h + '.')})))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, cwd=ROOT,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return set(json.loads(p.stdout.strip().splitlines()[-1]))


def test_import_ldvkit_loads_no_heavy_module():
    assert _loaded_after("import ldvkit") == set()


@pytest.mark.parametrize("argv", [["--help"], ["sweep", "--help"], ["report", "--help"]])
def test_help_loads_no_heavy_module(argv):
    code = ("import contextlib, io\nfrom ldvkit.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
            f"    main({argv!r})")
    assert _loaded_after(code) == set()


def test_import_sim_does_not_load_numba():
    # the chain model and the Result are usable without the integrator's numba kernels
    code = "import sim\nch = sim.paper_chain('R1', 10)\nassert ch.n_beads == 10"
    assert _loaded_after(code) == set()


def test_sweep_worker_path_needs_no_signal_processing(tmp_path):
    # a sweep's worker (warm-up, simulation, every built-in metric) needs numba, not scipy.signal, pyFFTW
    # or matplotlib; the parent's outputs need pandas and h5py
    code = ("from ldvkit import sweep\n"
            "from ldvkit.sweep.runner import warm_worker\n"
            "warm_worker()\n"
            f"df = sweep.run({{'mass_ratio': [1.0]}}, n_beads=30, energy_at=[10], jobs=1, out={str(tmp_path)!r})\n"
            "assert list(df['status']) == ['ok'], df['error'].tolist()")
    assert _loaded_after(code) == {"numba", "pandas", "h5py"}


def test_analysis_import_is_light_but_spectra_still_work():
    # ldvkit.analysis imports nothing heavy; the first spectrum loads scipy.signal and pyFFTW itself
    assert _loaded_after("import ldvkit.analysis") == set()
    code = ("import numpy as np\nimport ldvkit.analysis\n"
            "x = np.sin(2 * np.pi * 50e3 * np.arange(512) / 1e6)\n"
            "from ldvkit.analysis._fft import fft_backend\nimport scipy\n"
            "with fft_backend():\n    f, P = scipy.signal.periodogram(x, fs=1e6)\n"
            "assert abs(f[np.argmax(P)] - 50e3) < 1e6 / 512")
    assert {"scipy.signal", "pyfftw"} <= _loaded_after(code)


def test_report_start_up_loads_no_heavy_module():
    # what `ldvkit report` imports before its clock starts (summary.json timings_s total_s): scipy.optimize,
    # scipy.special/fft, matplotlib and numba load where the report first needs them (impact fits, the kernel
    # table, the figures, the compiled resampling loop), scipy.signal not at all (issue 21: start-up < 1 s)
    assert _loaded_after("import ldvkit.commands.report\nimport ldvkit.report.build") == set()


def test_the_alignment_loads_what_it_needs_when_it_runs(tmp_path):
    # the lazy imports are real: aligning shots loads scipy.optimize (the onset fit) and numba (the resampling
    # loop), and neither scipy.signal nor matplotlib (the shots are made here: synth itself needs scipy.signal)
    from ldvkit import synth
    run = synth.generate("R1", repetitions=2, particles=[1, 2], seed=1)
    (tmp_path / "shots.pkl").write_bytes(pickle.dumps(run.shots))
    code = ("import pickle\nfrom ldvkit import align\n"
            f"shots = pickle.loads(open({str(tmp_path / 'shots.pkl')!r}, 'rb').read())\n"
            "p = align.process(shots)\n"
            "assert len(p.items) == 4 and p.stitching == 'rescaled'")
    loaded = _loaded_after(code)
    assert {"scipy.optimize", "numba"} <= loaded and not {"scipy.signal", "matplotlib"} & loaded
