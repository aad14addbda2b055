"""Resident memory of this process on Linux, for the memory benchmarks (``/proc/self/status``).

``reset_peak()`` writes 5 to ``/proc/self/clear_refs``, which resets the high-water mark ``VmHWM`` (and with it
``getrusage``'s ``ru_maxrss``), so ``peak()`` after a stage is that stage's peak.
"""


def status(key: str) -> int:
    """A ``/proc/self/status`` field (``"VmRSS"``, ``"VmHWM"``), bytes."""
    key = key.rstrip(":") + ":"
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def rss() -> int:
    """Resident set size now, bytes."""
    return status("VmRSS")


def peak() -> int:
    """Resident set size's high-water mark since the last :func:`reset_peak`, bytes."""
    return status("VmHWM")


def reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
