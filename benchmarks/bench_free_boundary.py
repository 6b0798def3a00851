"""The free-boundary formulation (4.17) against the expansion, per cardiac cycle (not a test).

The latex tube of Table 4.1 from rest, p(0, t) = A (1 − cos 2πt)² with A = 2133 Pa (its peak
is the 64 mmHg of section 7) and the outlet the same wave 44.6 ms later (the transit time of
the shipped latex experiment; no mean pressure drop, so no mean flow builds up), two cycles,
δ ≈ 0.08. For each grid: CPU time per cycle (one core; the median of seven runs) of the
free-boundary formulation with the ε-correction and of the expansion with both corrections —
the ratio is the median of the seven ratios of consecutive runs of the two, since this
machine's speed drifts by ±5 % within minutes —
and the error each reaches in η, Q and the velocity profile at mid-tube against a fine
free-boundary reference with the ε-correction (64 cells × 16 nodes, Δt = 1.25 ms) over the run
(``pipeline.regime.expansion_error``, every 5 ms). The goal of the issue: the free-boundary
formulation within 3× of the expansion per cycle.

The last rows: the free-boundary formulation on the coarse grid with steps of 10 and 20 ms,
each run paired with one of the expansion on 16 × 12 with 5 ms
(errors against the reference every 20 ms): the cost at which it still reaches errors far
below the expansion's, which cannot do better than its O(δ²) in any grid.

``--shipped``: the shipped experiments' free-boundary simulations instead (the aortic
bifurcation's and the carotid's ``free_boundary`` and ``free_boundary_epsilon``, as
``pipeline run`` builds them): processor time of each (periodic start and run; one OpenBLAS
thread, as the ``pipeline`` command runs), the shooting's periods and linearisation steps,
the steps stepped in all and the processor time per step.

Run: ``python benchmarks/bench_free_boundary.py [--shipped]`` (``--shipped``: with
``OPENBLAS_NUM_THREADS=1``, as the ``pipeline`` command).
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from helpers import fluid, numerics, quiet_start, vessel  # noqa: E402

from pipeline import regime  # noqa: E402
from pipeline.model import FreeBoundary, ModelOptions, Problem, Simulation  # noqa: E402
from pipeline.model.boundary import DelayedWaveform  # noqa: E402

CYCLES = 2
AMPLITUDE_PA = 8532.6 / 4
REPEATS = 7


def run(kind: str, nz: int, nr: int, dt: float, out: float = 5e-3):
    pr = Problem(vessel(), fluid(), quiet_start(AMPLITUDE_PA), DelayedWaveform(quiet_start(AMPLITUDE_PA), 0.0446))
    num = replace(numerics(float(CYCLES), nz, nr, dt, out=out), radial_basis="spectral")
    t0 = time.process_time()
    if kind == "free-boundary":
        sim = FreeBoundary(pr, num, ModelOptions(("epsilon",), formulation="free-boundary"))
    else:
        sim = Simulation(pr, num, ModelOptions(("delta", "epsilon")))
    res = sim.run()
    res.radius_m = pr.vessel.radius_m
    return res, (time.process_time() - t0) / CYCLES, getattr(sim, "iterations", None)


def at_times(res, times: np.ndarray):
    """The output rows of ``res`` at ``times`` [s] (a subset of its own), for the errors."""
    rows = np.nonzero(np.isin(np.round(res.time_s / 1e-4), np.round(times / 1e-4)))[0]
    return SimpleNamespace(
        time_s=res.time_s[rows],
        probes={k: np.asarray(v)[rows] for k, v in res.probes.items()},
        r_mid_m=res.r_mid_m[rows],
        vz_mid_m_s=res.vz_mid_m_s[rows],
    )


def errors(ref, res) -> list[float]:
    if res.time_s.size != ref.time_s.size:
        ref = at_times(ref, res.time_s)
    return [regime.expansion_error(ref, res, q) for q in ("eta", "flow", "profile")]


def row(label: str, kind: str, cpu: float, ratio: float, its, errs) -> str:
    passes = f"{np.mean(its):.1f}" if its else "-"
    return (
        f"{label:>16} {kind:>14} {cpu * 1e3:9.1f} {ratio:6.2f} {passes:>6} "
        + " ".join(f"{e:9.2e}" for e in errs[:2])
        + f" {errs[2]:10.2e}"
    )


def shipped() -> None:
    """The shipped experiments' free-boundary simulations (``--shipped`` above)."""
    import os

    from pipeline.experiments import load_experiment
    from pipeline.model import free_boundary, network_free_boundary
    from pipeline.runs import simulate
    from pipeline.validation import _datasets, build_configs, calibrate

    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores shared), OPENBLAS_NUM_THREADS={threads}")
    steps = [0]
    for cls in (free_boundary.FreeBoundary, network_free_boundary.NetworkFreeBoundary):

        def counted(self, *args, _step=cls.step):
            steps[0] += 1
            return _step(self, *args)

        cls.step = counted  # type: ignore[method-assign]
    for name in ("boileau-aortic-bifurcation", "boileau-common-carotid"):
        exp = load_experiment(ROOT / "experiments" / f"{name}.toml")
        data = _datasets(exp, ROOT / "datasets")
        for label, cfg in build_configs(exp, data, calibrate(exp, data)).items():
            if cfg.options.formulation != "free-boundary":
                continue
            steps[0] = 0
            t0 = time.process_time()
            res = simulate(cfg)
            cpu = time.process_time() - t0
            shot = res.arrays.periodicity["shooting"]
            print(
                f"{name} {label}: {cpu:.2f} s processor time; shooting {shot['method']} {shot['periods']} periods + "
                f"{shot['jacobian_steps']} linearisation steps of {shot['steps_per_period']}; {steps[0]} steps in all "
                f"({cpu / steps[0] * 1e3:.2f} ms a step with the observation)"
            )


def main() -> None:
    if "--shipped" in sys.argv[1:]:
        shipped()
        return
    ref, _, _ = run("free-boundary", 64, 16, 1.25e-3)
    print(f"latex tube from rest, delta = {regime.amplitude(ref):.3f}, {CYCLES} cycles;")
    print("errors against the free-boundary reference 64 x 16, dt = 1.25 ms (max over the run, mid-tube)")
    print(
        f"{'grid':>16} {'formulation':>14} {'ms/cycle':>9} {'ratio':>6} {'passes':>6} "
        f"{'err eta':>9} {'err Q':>9} {'err v_z(r)':>10}"
    )
    for nz, nr, dt in ((16, 12, 5e-3), (32, 12, 2.5e-3), (64, 14, 1.25e-3)):
        times: dict[str, list[float]] = {"expansion": [], "free-boundary": []}
        last = {}
        for _ in range(REPEATS):
            for kind, spent in times.items():
                res, cpu, its = run(kind, nz, nr, dt)
                spent.append(cpu)
                last[kind] = (res, its)
        ratio = float(np.median(np.array(times["free-boundary"]) / np.array(times["expansion"])))
        label = f"{nz} x {nr}, {dt * 1e3:g} ms"
        for kind, spent in times.items():
            res, its = last[kind]
            cpu = float(np.median(spent))
            print(row(label, kind, cpu, ratio if kind == "free-boundary" else 1.0, its, errors(ref, res)))
    for dt in (1e-2, 2e-2):
        spent, ratios = [], []
        for _ in range(REPEATS):
            base = run("expansion", 16, 12, 5e-3)[1]
            res, c, its = run("free-boundary", 16, 12, dt, out=2e-2)
            spent.append(c)
            ratios.append(c / base)
        cpu = float(np.median(spent))
        print(row(f"16 x 12, {dt * 1e3:g} ms", "free-boundary", cpu, float(np.median(ratios)), its, errors(ref, res)))
    print("(ratio: against the expansion on the same grid; the last rows: against it on 16 x 12, 5 ms)")


if __name__ == "__main__":
    main()
