"""One whole process measured: wall time, processor time and peak memory (for benchmarks)."""

from __future__ import annotations

import os
import subprocess
import time


def measure(argv: list[str], **popen) -> tuple[float, float, float]:
    """Run ``argv`` to its end: (wall time [s], processor time = user + system [s], peak RSS
    [MB]) of that process alone (``os.wait4``: its own resource usage, not every child's).
    On a shared machine the wall time stretches with the others' load, the processor time
    much less: quote both, and ratios measured in one run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, **popen)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise SystemExit(f"{' '.join(map(str, argv[:3]))} ... failed ({proc.returncode})")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0
