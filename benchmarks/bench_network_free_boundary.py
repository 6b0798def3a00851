"""The free-boundary problem (4.17) on a network: its cost per cell-step against the single
vessel's free boundary, and the periodic start's cost on the aortic bifurcation (not a test).

1. One vessel (16, 64, 256 cells, 12 spectral radial nodes, a flow inlet and a Windkessel)
   stepped 200 steps from rest by ``FreeBoundary`` and by ``NetworkFreeBoundary``: µs per
   cell-step, best of three, the two interleaved.
2. Trees of 3, 8 and 77 vessels (``bench_network.tree``, 16 cells each, a small smooth inflow
   so that every wall stays in the regime), 200 steps from rest: µs per cell-step, and the
   ratio to the single vessel's free boundary of the same total cells and of 16 cells.
3. The aortic bifurcation's ``free_boundary`` simulation
   (``experiments/simulations/boileau-aortic-bifurcation.toml`` with formulation
   "free-boundary", periodic_tolerance 1e-8, its defaults): the periodic start (shooting's
   periods, linearisation steps, residual, time) and the two stepped cycles.
4. ``--periodic``: the periodic start's methods on the bifurcation's free boundary, [] and
   ["epsilon"], to 1e-8 from the expansion's orbit: the dense linearisation
   ("newton-anderson"), the matrix-free iteration ("anderson") and plain stepping (periods,
   linearisation steps, processor time); with ``--from-rest`` plain stepping from rest too
   (a few minutes).
5. ``--adan56 CONFIG``: the matrix-free periodic start of ADAN56's free boundary (CONFIG: the
   ``pipeline import-openbf`` configuration with ``formulation = "free-boundary"``) to
   ``--tolerance`` (default 1e-6), every period's residual and processor time (about 100 s of
   processor time a period at n_free = 29: a long run).

Run: ``python benchmarks/bench_network_free_boundary.py [--periodic [--from-rest]] [--adan56 CONFIG]``.
On a shared machine times vary by 10–30 %, and by much more under load: docs/model.md gives
the figures with the load.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_network import FLUID, tree  # noqa: E402

from pipeline.config import load_any_config  # noqa: E402
from pipeline.model import (  # noqa: E402
    FlowEnd,
    FourierPressure,
    FreeBoundary,
    ModelOptions,
    NetworkProblem,
    Numerics,
    Problem,
    Segment,
    Vessel,
    WindkesselEnd,
    shooting,  # noqa: E402
)
from pipeline.model.network_free_boundary import NetworkFreeBoundary  # noqa: E402

FB = ModelOptions((), formulation="free-boundary")
#: A (1 − cos 2πt)² with A = 1e-5 m³/s: smooth from rest
INFLOW = FourierPressure(1.0, 1.5e-5, (-2e-5, 0.5e-5), ())
DT = 0.005


def _numerics(steps: int, cells: int) -> Numerics:
    t = steps * DT
    return Numerics(t, cells, 12, DT, t, t, t, start="rest", radial_basis="spectral")


#: Newton passes per step of the last simulation timed (predictor and corrector passes)
PASSES: list[float] = [0.0]


def _timed(make, steps: int) -> float:
    sim = make()
    t0 = time.perf_counter()
    sim.advance(steps) if isinstance(sim, NetworkFreeBoundary) else [None for _ in sim.advance(steps)]
    took = time.perf_counter() - t0
    PASSES[0] = sum(sim.iterations) / len(sim.iterations)
    return took


def single(cells: int, steps: int = 200) -> tuple[float, float]:
    """µs per cell-step of one vessel: FreeBoundary, NetworkFreeBoundary (best of 3, interleaved)."""
    v = Vessel(0.01, 0.4, 0.001, 4e5, 0.5, reference_pressure_pa=1e4, prestress_term=False)
    inlet, outlet = FlowEnd(INFLOW, "inlet"), WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    num = _numerics(steps, cells)
    net = NetworkProblem((Segment("v", v, None, inlet=inlet, outlet=outlet),), FLUID)
    one, two = [], []
    for _ in range(3):
        one.append(_timed(lambda: FreeBoundary(Problem(v, FLUID, inlet, outlet), num, FB), steps))
        two.append(_timed(lambda: NetworkFreeBoundary(net, num, {"v": cells}, FB), steps))
    scale = 1e6 / (steps * cells)
    return min(one) * scale, min(two) * scale


def network(n_vessels: int, steps: int = 200) -> tuple[float, int, float]:
    """(µs per cell-step, cells, Newton passes per step) of a random tree's free boundary (best of 3)."""
    pr = tree(n_vessels)
    pr = NetworkProblem(
        tuple(replace(s, inlet=FlowEnd(INFLOW, "inlet")) if s.parent is None else s for s in pr.segments), FLUID
    )
    num = _numerics(steps, 16)
    cells = {n: 16 for n in pr.names}
    best = min(_timed(lambda: NetworkFreeBoundary(pr, num, cells, FB), steps) for _ in range(3))
    total = sum(cells.values())
    return best * 1e6 / (steps * total), total, PASSES[0]


def bifurcation() -> None:
    cfg = load_any_config(ROOT / "experiments" / "simulations" / "boileau-aortic-bifurcation.toml")
    num = replace(cfg.numerics, periodic_tolerance=1e-8)
    t0 = time.perf_counter()
    sim = NetworkFreeBoundary(cfg.problem, num, cfg.cells, replace(cfg.options, formulation="free-boundary"))
    start = time.perf_counter() - t0
    shot = sim.shooting
    assert shot is not None
    t0 = time.perf_counter()
    res = sim.run()
    run = time.perf_counter() - t0
    cells = sum(cfg.cells.values())
    print(
        f"bifurcation free boundary ({cells} cells x {num.radial_nodes} radial nodes, dt {num.time_step_s:g} s): "
        f"periodic start {start:.1f} s (shooting: {shot.periods} periods + {shot.jacobian_steps} linearisation "
        f"steps = {shot.cost_periods:.2f} periods, residual {shot.residual:.2g}); two cycles {run:.1f} s "
        f"({res.steps} steps, {run / (res.steps * cells) * 1e6:.0f} us/cell-step with the observation); "
        f"periodicity {res.periodicity['change']['max']:.2g}, "
        f"junction mass {res.verification['junction_mass_balance']:.2g}"
    )


def _shot(sim, method: str, tol: float) -> tuple[shooting.ShootingReport, float]:
    """A periodic solve from the simulation's state: (report, processor time [s])."""
    t0 = time.process_time()
    if method == "stepping":
        rep = shooting.step_periods(sim, tol, max_periods=400)
    else:
        rep = shooting.shoot_periodic(sim, tol, method=method)
    return rep, time.process_time() - t0


def periodic_starts(from_rest: bool, tol: float = 1e-8) -> None:
    """The periodic start's methods on the bifurcation's free boundary (item 4 above)."""
    cfg = load_any_config(ROOT / "experiments" / "simulations" / "boileau-aortic-bifurcation.toml")
    num = replace(cfg.numerics, start="rest")
    for corrections in ((), ("epsilon",)):
        opts = replace(cfg.options, formulation="free-boundary", corrections=corrections)
        for method in ("newton-anderson", "anderson", "stepping") + (("from rest",) if from_rest else ()):
            sim = NetworkFreeBoundary(cfg.problem, num, cfg.cells, opts)
            if method != "from rest":
                sim.start_on_expansion_orbit()
            rep, cpu = _shot(sim, "stepping" if method == "from rest" else method, tol)
            n = shooting._State(sim).linearised.size
            print(
                f"bifurcation free boundary {list(corrections)} ({n} unknowns), {method}: {rep.periods} periods + "
                f"{rep.jacobian_steps} linearisation steps = {rep.cost_periods:.2f} periods, residual "
                f"{rep.residual:.2g} ({'met' if rep.converged else 'NOT met'}), {cpu:.1f} s processor time"
            )


def adan56(config: str, tol: float) -> None:
    """The matrix-free periodic start of ADAN56's free boundary (item 5 above)."""
    cfg = load_any_config(config)
    sim = NetworkFreeBoundary(cfg.problem, replace(cfg.numerics, start="rest"), cfg.cells, cfg.options)
    t0 = time.process_time()
    sim.start_on_expansion_orbit()
    print(f"ADAN56 free boundary: the expansion's orbit {time.process_time() - t0:.1f} s processor time", flush=True)
    residual = shooting._State.residual

    def reported(self, g):  # every period's residual as it is reached
        r = residual(self, g)
        print(f"  period: residual {r:.3g}, {time.process_time() - t0:.0f} s processor time so far", flush=True)
        return r

    shooting._State.residual = reported  # type: ignore[method-assign]
    try:
        rep, cpu = _shot(sim, "auto", tol)
    finally:
        shooting._State.residual = residual  # type: ignore[method-assign]
    n = shooting._State(sim).linearised.size
    print(
        f"ADAN56 free boundary ({n} unknowns, {rep.steps_per_period} steps a period): {rep.method}, {rep.periods} "
        f"periods, residual {rep.residual:.2g} ({'met' if rep.converged else 'NOT met'}), {cpu:.0f} s processor time"
    )


def main() -> None:
    args = sys.argv[1:]
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores shared)")
    if "--adan56" in args:
        tol = float(args[args.index("--tolerance") + 1]) if "--tolerance" in args else 1e-6
        adan56(args[args.index("--adan56") + 1], tol)
        return
    if "--periodic" in args:
        periodic_starts("--from-rest" in args)
        return
    for cells in (16, 64, 256):
        one, two = single(cells)
        ratio = two / one
        print(f"one vessel, {cells:4d} cells: FreeBoundary {one:6.1f} us/cell-step, network {two:6.1f} ({ratio:.2f}x)")
    base16 = single(16)[0]
    for n in (3, 8, 77):
        us, total, passes = network(n)
        ref = single(total)[0]
        print(
            f"tree of {n:3d} vessels ({total} cells): {us:6.1f} us/cell-step, {passes:.2f} Newton passes a step "
            f"(one vessel of {total} cells: {PASSES[0]:.2f}); {us / ref:.2f}x one vessel of {total} cells, "
            f"{us / base16:.2f}x one of 16"
        )
    bifurcation()


if __name__ == "__main__":
    main()
