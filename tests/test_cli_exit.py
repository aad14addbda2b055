"""``ldvkit`` (the console script, ``python -m ldvkit``) leaves through ``cli.entry``: main's exit code,
the exit handlers run, the output complete, and no interpreter teardown (issue 21)."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import atexit, sys, threading, time
from ldvkit import cli
done = []
t = threading.Thread(target=lambda: (time.sleep(0.3), done.append(1)))   # a thread that is not a daemon
t.start()
atexit.register(lambda: print("exit handler ran; thread finished:", bool(done), flush=True))
sys.argv = ["ldvkit"] + sys.argv[1:]
cli.entry()
"""


def _probe(*args):
    return subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, cwd=ROOT)


def test_entry_returns_main_exit_code_after_exit_handlers_and_threads(tmp_path):
    r = _probe("simulate", "--case", "AR1", "--beads", "8", "--t-end", "1e-4", "-o", str(tmp_path / "a.h5"))
    assert r.returncode == 0, r.stderr
    assert "exit handler ran; thread finished: True" in r.stdout
    assert (tmp_path / "a.h5").stat().st_size > 0
    bad = _probe("inspect", str(tmp_path / "missing.csv"))
    assert bad.returncode == 1 and "missing.csv: no such file" in bad.stdout + bad.stderr
    assert "exit handler ran; thread finished: True" in bad.stdout


def test_python_m_ldvkit_report_writes_everything(tmp_path):
    out = tmp_path / "r"
    r = subprocess.run([sys.executable, "-m", "ldvkit", "report", str(ROOT / "sample_data" / "AR1"), "-o", str(out),
                        "-q", "--jobs", "2"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["n_ok"] == s["n_shots"] > 0 and (out / "report.html").stat().st_size > 0
