"""How fast each command answers SIGINT and SIGTERM, at several moments of its run (not a test).

Issue 23's goal: every command answers within 2 s at any moment, workers included. For
``pipeline run`` (two experiments, into a runs folder that already holds them, so recordings
and figures are written by its worker), ``pipeline sweep`` (a small grid on two workers) and
``pipeline simulate`` (a long run), the command is started, signalled at fractions of its
uninterrupted wall time, and the time from the signal to the exit of the whole process group
(the workers included) is measured; also whether any process of the group outlived the command.

Run: ``python benchmarks/bench_signals.py`` (about two minutes; figures vary with the load).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
FRACTIONS = (0.1, 0.3, 0.5, 0.7, 0.9)
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _answer(argv: list[str], after_s: float, sig: int) -> tuple[float, int, bool]:
    """(seconds from the signal to the command's exit, its exit code, a process of its group
    still alive 2 s after it exited)."""
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    time.sleep(after_s)
    t0 = time.perf_counter()
    proc.send_signal(sig)
    try:
        code = proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return float("inf"), -9, True
    took = time.perf_counter() - t0
    time.sleep(2.0)
    left = _group_alive(proc.pid)
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
    return took, code, left


def _whole(argv: list[str], repeats: int = 2) -> float:
    """The uninterrupted wall time, the shortest of ``repeats`` runs (a first run is slower:
    the moments are fractions of a warm one, so that they fall inside the run)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        runs = tmp_path / "runs"
        two = ["armentano-human-femoral", "texas-heart-latex-tube"]
        run = [PY, "-m", "pipeline", "run", *two, "--runs", str(runs), "--quiet"]
        base = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"
        sweep_file = tmp_path / "s.toml"
        sweep_file.write_text(
            f'[sweep]\nbase = "{base}"\n[sweep.grid]\n'
            '"vessel.young_modulus_pa" = [0.8e6, 0.9e6, 1.0e6, 1.1e6, 1.2e6, 1.3e6]\n"numerics.duration_s" = [4.0]\n'
        )
        long_cfg = tmp_path / "long.toml"
        long_cfg.write_text(base.read_text().replace("duration_s = 2.0", "duration_s = 60.0"))
        for f in base.parent.glob("*.csv"):
            shutil.copy(f, tmp_path / f.name)
        commands = {
            "run": run,
            "sweep": [PY, "-m", "pipeline", "sweep", str(sweep_file), "--out", str(tmp_path / "sw"), "--workers", "2"],
            "simulate": [PY, "-m", "pipeline", "simulate", str(long_cfg), "--out", str(tmp_path / "sim"), "--quiet"],
        }
        _whole(run)  # the runs folder holds the two experiments: a run replaces them
        print(f"{'command':9} {'signal':8} {'at':>5} {'answer [s]':>11} {'exit':>5} {'left over':>9}")
        worst = 0.0
        for name, argv in commands.items():
            whole = _whole(argv)
            if name == "sweep":
                shutil.rmtree(tmp_path / "sw")
            for sig in SIGNALS:
                for frac in FRACTIONS:
                    took, code, left = _answer(argv, frac * whole, sig)
                    if code == 0:  # it finished before the signal came: no answer to measure
                        print(f"{name:9} {signal.Signals(sig).name:8} {frac:5.0%} {'finished first':>11}")
                        continue
                    worst = max(worst, took)
                    print(f"{name:9} {signal.Signals(sig).name:8} {frac:5.0%} {took:11.3f} {code:5d} {str(left):>9}")
                    if name == "sweep":
                        shutil.rmtree(tmp_path / "sw", ignore_errors=True)
            print(f"{name:9} uninterrupted: {whole:.2f} s")
        print(f"worst answer: {worst:.3f} s (goal: 2 s)")


if __name__ == "__main__":
    main()
