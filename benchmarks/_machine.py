"""The machine line every benchmark prints first (CPU model, cores, load): timings are only comparable
between runs on the same machine under a similar load."""
import os
import platform
import subprocess


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next(line.split(":", 1)[1].strip() for line in out.splitlines() if "Model name" in line)
    except Exception:  # noqa: BLE001 - informational only
        model = platform.processor()
    return f"{model}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}"
