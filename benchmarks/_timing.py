"""Timing helpers the benchmark scripts share: the best of repeated in-process runs, a child
process's wall and CPU time, and a one-line description of the machine."""
from __future__ import annotations

import os
import platform
import resource
import subprocess
import time
from pathlib import Path


def best(fn, repeat: int = 5) -> float:
    """Shortest wall time of ``repeat`` calls of ``fn()``, s."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def machine() -> str:
    """CPU model, cores and the Python and numpy versions."""
    import numpy as np

    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def child(argv, env=None) -> tuple:
    """Wall and CPU (user + system) time of a child process (with environment ``env``, or
    this one's), s."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{argv} exited {proc.returncode}: {proc.stderr[-400:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def whole(argv, repeat: int = 3) -> tuple:
    """Best wall and best CPU time of ``repeat`` runs of a whole process, s."""
    runs = [child(argv) for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)
