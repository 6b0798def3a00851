"""Command line: ``pipeline simulate CONFIG --out DIR`` and ``pipeline run``."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

from . import __version__
from .errors import EXIT_USER_ERROR, PipelineError
from .model.errors import ModelError
from .progress import Progress

__all__ = ["main"]

PROJECT_ROOT = Path(__file__).resolve().parent.parent


def _node_range(nodes: dict[str, int]) -> str:
    """The vessels' radial nodes as "12" or "9-30"."""
    lo, hi = min(nodes.values()), max(nodes.values())
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def _simulate(config: Path, out: Path, quiet: bool, csv: bool = False) -> Path:
    from .atomic import check_output_folder, refuse_if_locked
    from .config import NetworkConfig, load_any_config
    from .run_writer import run_simulation

    cfg = load_any_config(config)
    check_output_folder(out)  # before the run: a folder of the user's own is refused at once
    refuse_if_locked(out, "pipeline simulate")
    bar = Progress(f"simulate {config.name}")
    try:
        result = run_simulation(cfg, out, progress=bar, csv=csv)
    finally:
        bar.close()
    for w in result.warnings:
        print(f"pipeline simulate: warning: {config}: {w}", file=sys.stderr)
    if not quiet and isinstance(cfg, NetworkConfig):
        print(
            f"{config}: {result.steps} steps ({len(cfg.cells)} vessels, {sum(cfg.cells.values())} cells x "
            f"{_node_range(cfg.radial_nodes)} radial nodes, dt = {cfg.numerics.time_step_s:.4g} s) in "
            f"{result.wall_time_s:.2f} s -> {out}"
        )
    elif not quiet:
        print(
            f"{config}: {result.steps} steps ({cfg.numerics.axial_cells} x {cfg.numerics.radial_nodes} grid, "
            f"dt = {cfg.numerics.time_step_s:.4g} s) in {result.wall_time_s:.2f} s -> {out}"
        )
    return out


def cmd_simulate(args: argparse.Namespace) -> int:
    _simulate(Path(args.config), Path(args.out), args.quiet, args.csv)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """The CSV export of a simulation folder's tables (or of every simulation of a run folder)."""
    from .errors import ConfigError
    from .runfolder import PROBES_FILE, export_tables

    folder = Path(args.folder)
    sims = [folder] if (folder / PROBES_FILE).is_file() or (folder / "probes.csv").is_file() else []
    sims = sims or sorted(p.parent for p in folder.glob(f"*/{PROBES_FILE}"))
    if not sims:
        raise ConfigError(folder, "folder", str(folder), f"a simulation folder (holding {PROBES_FILE}) or a run folder")
    for sim in sims:
        for path in export_tables(sim):
            if not args.quiet:
                print(path)
    return 0


def _experiments(root: Path, names: list[str]):
    from .datasets import dataset_roots, known_datasets
    from .experiments import load_experiment
    from .extract import EXTRACTORS

    files = sorted((root / "experiments").glob("*.toml"))
    by_name = {f.stem: f for f in files}
    for n in names:
        if n not in by_name:
            raise PipelineError(f"unknown experiment {n!r}: expected one of {sorted(by_name)}")
    chosen = [by_name[n] for n in names] if names else files
    if not chosen:
        raise PipelineError(f"{root / 'experiments'}: no experiment (*.toml) found")
    known = set(known_datasets(dataset_roots(root)))
    return [load_experiment(f, EXTRACTORS, known) for f in chosen]


def _finished(root: Path, runs: Path, names: list[str]):
    """The named experiments, or (none named) those with a finished run in ``runs``."""
    if names:
        exps = _experiments(root, names)
        for e in exps:
            if not (runs / e.name / "metrics.json").exists():
                raise PipelineError(f"{runs / e.name}: no finished run (run `pipeline run {e.name}` first)")
        return exps
    done = [f.stem for f in sorted((root / "experiments").glob("*.toml")) if (runs / f.stem / "metrics.json").exists()]
    if not done:
        raise PipelineError(
            f"{runs}: no finished run of the experiments in {root / 'experiments'} (`pipeline run` first)"
        )
    return _experiments(root, done)


def _verdict(m: dict) -> str:
    return {True: "pass", False: "FAIL", None: "info"}[m["passed"]]


def cmd_run(args: argparse.Namespace) -> int:
    """Every shipped experiment (or those named) end to end into runs/<experiment>/.

    Each experiment's folder is built beside its final place, recorded and drawn there, and
    swapped in only once complete: an interrupt or a failure at any moment leaves every
    earlier folder as it was, or complete and new (the message names those)."""
    from .atomic import StagedDirectory, check_output_folder, folder_lock
    from .background import BackgroundRecorder
    from .datasets import dataset_roots
    from .run_warnings import warning_lines
    from .run_writer import add_timing, stage_experiment
    from .validation import run_experiment

    exps = _experiments(Path(args.root), args.names)  # all are checked before any runs
    runs = Path(args.runs)
    for exp in exps:  # a folder that is not ours to replace is refused before anything runs
        check_output_folder(runs / exp.name)
    undeclared: list[str] = []
    staged: dict[Path, StagedDirectory] = {}
    kept: list[str] = []
    try:
        with folder_lock(runs, "pipeline run"), BackgroundRecorder() as recorder:
            for exp in exps:
                bar = Progress(f"run {exp.name}")
                try:
                    run = run_experiment(exp, runs, dataset_roots(Path(args.root)), write=False, progress=bar)
                finally:
                    bar.close()
                stage = stage_experiment(run, runs / exp.name)
                staged[stage.path] = stage
                recorder.submit(stage.path)
                undeclared += [m["id"] for m in run.metrics if not m["as_declared"]]
                if not args.quiet:
                    n_fail = sum(m["passed"] is False for m in run.metrics)
                    n_gap = sum(m["passed"] is False and bool(m["known_gap"]) for m in run.metrics)
                    print(
                        f"{exp.name}: {len(run.metrics)} metrics, {n_fail} over threshold ({n_gap} known gaps)"
                        f" -> {runs / exp.name}"
                    )
                for line in warning_lines(exp.name, {label: res.warnings for label, res in run.results.items()}):
                    print(f"pipeline run: warning: {line}", file=sys.stderr)
            # the report's on-the-spot verification, beside the worker's figures
            from .report.verification import verification_status

            verification = verification_status()
            for path, timing, waited in recorder.finish():
                parts = {f"record_{k}": timing[k] for k in ("load_s", "rrd_s", "mcap_s", "figure_s")}
                add_timing(path, {"record_s": sum(parts.values()), "record_wait_s": waited, **parts})
                stage = staged.pop(path)
                stage.commit()  # complete: figure, recordings and layout written
                kept.append(stage.final.name)
                if not args.quiet:
                    print(f"{stage.final.name}: recording.rrd, recording.mcap -> {stage.final}")
            # the report covers every finished run in the folder (a named run refreshes its part)
            ran = {e.name for e in exps}
            finished = [
                f.stem
                for f in sorted((Path(args.root) / "experiments").glob("*.toml"))
                if f.stem in ran or (runs / f.stem / "metrics.json").exists()
            ]
            out = _report(runs, finished, verification)
    except BaseException as exc:
        for stage in staged.values():
            if stage.committed:  # swapped in as the interrupt came: complete and new
                kept.append(stage.final.name)
            stage.discard()
        if isinstance(exc, KeyboardInterrupt | OSError | PipelineError) and kept:
            exc.kept = kept  # type: ignore[union-attr]  # named in main()'s one line
        raise
    if out is not None and not args.quiet:
        print(f"report -> {out / 'index.html'}")
    if undeclared:
        print(
            f"pipeline run: {len(undeclared)} verdict(s) differ from what the experiment files declare: "
            + ", ".join(undeclared),
            file=sys.stderr,
        )
        return 1
    return 0


def _report(runs: Path, names: list[str], verification: dict | None = None) -> Path:
    from .report import write_report

    return write_report(runs, names, verification=verification)


def cmd_report(args: argparse.Namespace) -> int:
    """Write runs/report/ from the finished runs of every shipped experiment (or those named)."""
    exps = _finished(Path(args.root), Path(args.runs), args.names)
    out = _report(Path(args.runs), [e.name for e in exps])
    if not args.quiet:
        print(f"report -> {out / 'index.html'}")
    return 0


def cmd_screenshot(args: argparse.Namespace) -> int:
    """Save the viewer's picture of a run's recording (retried until it shows the data)."""
    from .runfolder import check_recordings, load_run
    from .screenshot import screenshot

    folder = Path(args.run_dir)
    if (folder / "metrics.json").exists():
        load_run(folder)  # a run folder is read whole and checked, as record, report and check do
        check_recordings(folder)
    out = screenshot(folder / "recording.rrd", Path(args.out) if args.out else folder / "screenshot.png")
    if not args.quiet:
        print(f"screenshot -> {out}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    """Rebuild recording.rrd and recording.mcap of a finished run folder."""
    from .recording import record_run

    for folder in args.run_dirs:
        t = record_run(Path(folder))
        if not args.quiet:
            print(f"{folder}: recording.rrd ({t['rrd_s']:.2f} s), recording.mcap ({t['mcap_s']:.2f} s)")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """List every metric over its threshold; exit 1 when a verdict differs from what its
    experiment file declares (a declared known gap is listed, and does not fail)."""
    from .runfolder import load_run
    from .validation import check_metrics

    exps = _finished(Path(args.root), Path(args.runs), args.names)
    for exp in exps:  # every folder read whole and checked before a verdict is printed
        load_run(Path(args.runs) / exp.name, every_vessel=True)
    failed = undeclared = 0
    for exp in exps:
        for m in check_metrics(Path(args.runs) / exp.name):
            if m["passed"] is False:
                failed += 1
            gap = " (known gap: " + m["known_gap"] + ")" if m.get("known_gap") else ""
            if not m.get("as_declared", m["passed"] is not False):
                undeclared += 1
                gap = " (NOT AS DECLARED)" if m["passed"] is False else " (passes, but is declared a known gap)"
            verdict = "FAIL" if m["passed"] is False else "PASS"
            print(
                f"{verdict} {exp.name} {m['id']} [{m.get('role', '?')}]: value {m['value']:.6g} {m['unit']}, "
                f"{m['compare']} score {m['score']} against threshold {m['threshold']} {m['threshold_unit']}{gap}"
            )
    if undeclared:
        print(f"{undeclared} verdict(s) differ from what the experiment files declare; {failed} over threshold")
        return 1
    if failed:
        print(f"{failed} metric(s) over threshold, each a declared known gap, in {len(exps)} experiment(s)")
    else:
        print(f"every judged metric within its threshold, in {len(exps)} experiment(s)")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the wall parameters an experiment's data allow; print values, uncertainty, residual."""
    from .datasets import dataset_roots
    from .validation import _datasets, calibrate

    (exp,) = _experiments(Path(args.root), [args.experiment])
    datasets = _datasets(exp, dataset_roots(Path(args.root)))
    cal = calibrate(exp, datasets)
    if not cal:
        print(f"{exp.name}: the data hold no series to fit (only reported moduli); nothing to calibrate")
        return 0
    e, s = cal["vessel.young_modulus_pa"], cal["vessel.young_modulus_pa.sigma"]
    if exp.calibration.get("method") == "pressure-diameter-series":
        print(
            f"{exp.name}: E = {e:.6g} Pa +- {s:.3g} Pa (least-squares standard error), "
            f"residual {cal['residual_pa']:.3g} Pa"
        )
        if "vessel.wall_viscosity_pa_s" in cal:
            print(
                f"  hC_v/R = {cal['vessel.wall_viscosity_pa_s']:.6g} Pa s "
                f"+- {cal['vessel.wall_viscosity_pa_s.sigma']:.3g} Pa s"
            )
        print(f"  method: {cal['method']}")
        return 0
    print(f"{exp.name}: E = {e:.6g} Pa +- {s:.3g} Pa (reading resolution), residual {cal['residual_pa']} Pa")
    print(f"  method: {cal['method']}")
    if cal.get("wall_law") == "deformed":
        print(
            f"  by the paper's linear law of (4.17) instead: E = {cal['linear_law_young_modulus_pa']:.6g} Pa +- "
            f"{cal['linear_law_young_modulus_sigma_pa']:.3g} Pa"
        )
    print(f"  paper: E = {cal['paper_value_pa']:.6g} Pa; readings of section 7 tried:")
    for c in cal["conventions"]:
        print(
            f"    {c['young_modulus_pa']:.6g} Pa  ({c['radius']}, sigma = {c['poisson_ratio']}, {c['prestress']}, "
            f"bending factor {'on' if c['bending_factor'] else 'off'})"
        )
    cc = cal["closest_convention"]
    dev = cc["young_modulus_pa"] / cal["paper_value_pa"] - 1
    print(
        f"  closest to the paper: {cc['young_modulus_pa']:.6g} Pa ({100 * dev:+.2f} %), {cc['radius']}, sigma = "
        f"{cc['poisson_ratio']}, {cc['prestress']}"
    )
    if args.simulated:
        from .sweep.calibrate import calibrate_by_simulation

        ds = datasets[exp.calibration["dataset"]]
        target = ds.fact("maximal_displacement_mid")
        sigma = math.sqrt(2) * 0.5 * float(exp.calibration.get("reading_resolution_m", 1e-4))
        fit = calibrate_by_simulation(
            str(exp.path),
            "experiment",
            "vessel.young_modulus_pa",
            "max_displacement_mid",
            target,
            sigma,
            0.8 * e,
            1.3 * e,
            7,
            args.scheduler,
            args.workers,
        )
        print(
            f"  by simulation (max displacement at mid-tube = {target} m, on the sweep executors): "
            f"E = {fit.value:.6g} Pa +- {fit.sigma:.3g} Pa, fit residual {fit.residual_rms:.3g} m"
        )
    return 0


def cmd_dataset_checksums(args: argparse.Namespace) -> int:
    """Refresh the SHA-256 checksums of a dataset's manifest after a deliberate edit."""
    from .datasets import DATASETS_DIR, update_checksums

    for rel, digest in update_checksums(args.name, Path(args.root) if args.root else DATASETS_DIR).items():
        print(f"{args.name}/{rel}: {digest}")
    return 0


def cmd_import_openbf(args: argparse.Namespace) -> int:
    """Write an openBF model (YAML) as a network configuration and its inflow table."""
    from .openbf import import_openbf, write_imported

    model = Path(args.model)
    imported = import_openbf(model, args.inflow)
    written = write_imported(imported, Path(args.out), model.name)
    for note in imported.notes:
        print(f"pipeline import-openbf: note: {model}: {note}", file=sys.stderr)
    if not args.quiet:
        print(f"{model}: {len(imported.vessels)} vessels, period {imported.period_s:g} s -> {written}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a parameter sweep (resumable) on a local pool or on Dask."""
    from .sweep import load_sweep, run_sweep
    from .sweep.executors import check_options

    check_options(args.scheduler, args.workers)  # before the sweep is loaded or a folder made
    run_sweep(load_sweep(args.sweep), Path(args.out), args.scheduler, args.workers, args.quiet)
    return 0


DESCRIPTION = (
    "The validation pipeline of the reduced viscoelastic FSI model of Canic et al. (2006): "
    "load -> simulate -> compare -> record -> report. Exit status: 0 done, 1 a verdict differs from "
    "what an experiment file declares (run, check) or the system failed (disk, permissions), "
    "2 bad input, 130/143 interrupted (Ctrl-C / SIGTERM)."
)


def extractor_lines() -> list[str]:
    """Every metric extractor as ``name(arguments)`` and the first sentence of its docstring
    (``sim`` is the metric's ``simulation``, the other arguments go in ``args``)."""
    import inspect

    from .extract import EXTRACTORS

    out = []
    for name, fn in sorted(EXTRACTORS.items()):
        params = []
        for p in list(inspect.signature(fn).parameters.values())[1:]:  # the context first
            params.append(p.name if p.default is inspect.Parameter.empty else f"{p.name}={p.default!r}")
        doc = " ".join((inspect.getdoc(fn) or "").split("\n\n")[0].split())
        out.append(f"{name}({', '.join(params)})" + (f": {doc}" if doc else ""))
    return out


def cmd_list(args: argparse.Namespace) -> int:
    """The shipped experiments with their question, and the datasets with their kinds (with
    ``--extractors``: the metric extractors and their arguments)."""
    from .datasets import dataset_roots, known_datasets, load_dataset

    if args.extractors:
        for line in extractor_lines():
            print(line)
        return 0

    for exp in _experiments(Path(args.root), []):
        roles = sorted({m.role for m in exp.metrics})
        print(f"{exp.name}: {exp.title}")
        print(f"    question: {exp.question}")
        print(f"    datasets: {', '.join(exp.datasets)}; metric roles: {', '.join(roles)}")
    print()
    for name, where in sorted(known_datasets(dataset_roots(Path(args.root))).items()):
        ds = load_dataset(name, where)
        kinds = sorted(set(ds.facts["kind"]) if len(ds.facts) else set())
        kinds = sorted(set(kinds) | {k for cols in ds.series_kinds.values() for k in cols.values()})
        print(f"dataset {ds.name}: {len(ds.facts)} facts, {len(ds.series)} series; kinds: {', '.join(kinds)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pipeline", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"pipeline {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    quiet = "print nothing but errors and warnings"
    root = (
        "project folder holding experiments/ and, optionally, datasets/ (looked up before the shipped "
        "ones; default: this checkout)"
    )
    runs = "runs folder (default: runs)"
    s = sub.add_parser(
        "simulate",
        help="run one simulation configuration",
        description=(
            "Run one simulation configuration and write its files as it goes (probes.parquet, "
            "profiles_mid.parquet, fields.nc, config.resolved.toml, summary.json; docs/formats.md)."
        ),
    )
    s.add_argument("config", help="simulation configuration (TOML; see the README)")
    s.add_argument(
        "--out",
        required=True,
        help="output folder (written when the run completes; an earlier one is replaced only if the pipeline wrote it)",
    )
    s.add_argument("--csv", action="store_true", help="also export the tables as probes.csv and profiles_mid.csv")
    s.add_argument("--quiet", action="store_true", help=quiet)
    s.set_defaults(func=cmd_simulate)
    ex = sub.add_parser(
        "export",
        help="export a simulation's tables as CSV",
        description=(
            "Write probes.csv and profiles_mid.csv beside probes.parquet and profiles_mid.parquet of a simulation "
            "folder (or of every simulation of a run folder); every double in its shortest exact form."
        ),
    )
    ex.add_argument("folder", help="a simulation folder (pipeline simulate --out) or a run folder (runs/<experiment>)")
    ex.add_argument("--quiet", action="store_true", help=quiet)
    ex.set_defaults(func=cmd_export)
    for name, func, text in (
        (
            "run",
            cmd_run,
            "run the shipped experiments (or those named) end to end: simulations, metrics, recordings, report",
        ),
        (
            "check",
            cmd_check,
            "list the metrics over their thresholds; exit 1 when a verdict differs from its experiment file",
        ),
        ("report", cmd_report, "write runs/report/index.html and report.md from the finished runs"),
    ):
        r = sub.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        r.add_argument("names", nargs="*", help="experiment names (default: all; see pipeline list)")
        r.add_argument("--root", default=str(PROJECT_ROOT), help=root)
        r.add_argument("--runs", default="runs", help=runs)
        r.add_argument("--quiet", action="store_true", help=quiet)
        r.set_defaults(func=func)
    li = sub.add_parser(
        "list",
        help="the shipped experiments and datasets",
        description=(
            "List the shipped experiments (title, question, datasets, metric roles) and the datasets (kinds of data)."
        ),
    )
    li.add_argument("--root", default=str(PROJECT_ROOT), help=root)
    li.add_argument(
        "--extractors", action="store_true", help="the metric extractors, each with its arguments and what it returns"
    )
    li.set_defaults(func=cmd_list)
    rec = sub.add_parser(
        "record",
        help="rebuild the Rerun and MCAP recordings of finished runs",
        description=(
            "Rebuild recording.rrd and recording.mcap of finished run folders (the same code path as pipeline run)."
        ),
    )
    rec.add_argument("run_dirs", nargs="+", help="run folders (runs/<experiment>)")
    rec.add_argument("--quiet", action="store_true", help=quiet)
    rec.set_defaults(func=cmd_record)
    shot = sub.add_parser(
        "screenshot",
        help="save what the Rerun viewer shows of a run's recording",
        description=(
            "Open RUN_DIR/recording.rrd in a headless Rerun viewer and save its picture (1920 x 1080) to "
            "RUN_DIR/screenshot.png once it shows the data (needs a Vulkan driver, e.g. Debian's mesa-vulkan-drivers)."
        ),
    )
    shot.add_argument("run_dir", help="a run folder (runs/<experiment>) with its recording.rrd")
    shot.add_argument("--out", default=None, help="the PNG to write (default RUN_DIR/screenshot.png)")
    shot.add_argument("--quiet", action="store_true", help=quiet)
    shot.set_defaults(func=cmd_screenshot)
    sw = sub.add_parser(
        "sweep",
        help="a parameter sweep on a local process pool or on Dask",
        description=(
            "Run a parameter sweep (grid, Latin hypercube, Sobol), resumable, on a local process pool or on Dask."
        ),
    )
    sw.add_argument("sweep", help="sweep file (TOML; see the README)")
    sw.add_argument("--out", required=True, help="results folder (a folder of the same sweep is resumed)")
    sw.add_argument(
        "--scheduler",
        default=None,
        help=(
            "'local' (a Dask LocalCluster), 'slurm' (dask-jobqueue), or tcp://HOST:PORT (default: a local process pool)"
        ),
    )
    sw.add_argument("--workers", type=int, default=None, help="number of workers (default: one per core)")
    sw.add_argument("--quiet", action="store_true", help=quiet)
    sw.set_defaults(func=cmd_sweep)
    c = sub.add_parser(
        "calibrate",
        help="fit wall parameters to an experiment's data",
        description="Fit the wall parameters an experiment's data allow (E from the two diameters of section 7).",
    )
    c.add_argument("experiment", help="experiment name (see pipeline list)")
    c.add_argument("--root", default=str(PROJECT_ROOT), help=root)
    c.add_argument("--simulated", action="store_true", help="also fit E by simulations (on the sweep executors)")
    c.add_argument(
        "--scheduler", default=None, help="with --simulated: as for sweep, 'local', 'slurm' or tcp://HOST:PORT"
    )
    c.add_argument(
        "--workers", type=int, default=None, help="with --simulated: number of workers (default: one per core)"
    )
    c.set_defaults(func=cmd_calibrate)
    d = sub.add_parser(
        "dataset-checksums",
        help="rewrite a dataset manifest's checksums after editing its files",
        description="Rewrite the SHA-256 checksums of a dataset's manifest after a deliberate edit of its files.",
    )
    d.add_argument("name", help="dataset folder name under datasets/")
    d.add_argument("--root", default=None, help="datasets folder (default: the project's datasets/)")
    d.set_defaults(func=cmd_dataset_checksums)
    o = sub.add_parser(
        "import-openbf",
        help="write an openBF model (YAML) as a network configuration",
        description=(
            "Write an openBF network model (YAML) as a network configuration OUT/<project_name>.toml and its "
            "inflow table OUT/inflow.csv (docs/openbf.md: what is carried over, what is not)."
        ),
    )
    o.add_argument("model", help="the openBF model (YAML)")
    o.add_argument("--out", required=True, help="output folder (new, empty or written by the pipeline)")
    o.add_argument("--inflow", default=None, help="openBF's inlet file, if not the model's inlet_file beside it")
    o.add_argument("--quiet", action="store_true", help=quiet)
    o.set_defaults(func=cmd_import_openbf)
    return p


def _kept(exc: BaseException, otherwise: str) -> str:
    """What an interrupted or failed command left: the folders it finished (complete and
    new) and that nothing else was replaced."""
    kept = getattr(exc, "kept", None)
    if kept:
        return f"finished and kept: {', '.join(kept)}; every other earlier result left untouched"
    return otherwise


def _settled(argv: list[str] | None) -> None:
    """The command's work is done and its exit status known: as a program (no ``argv``),
    ignore Ctrl-C and SIGTERM from here on, so that a signal during the interpreter's teardown
    (when Python puts the default action back for the handlers it set) cannot turn a finished
    command into a silent death by signal."""
    import signal

    if argv is None:  # ignored process-wide (a mask is per thread; Python's teardown keeps SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status: 2 for a user error, 1 for a failure of the
    system (a full disk, a read-only folder), 130 or 143 for Ctrl-C or SIGTERM — each with
    one line on stderr, earlier results left untouched."""
    from .children import Interrupted, terminate_as_interrupt

    parser = build_parser()
    args = parser.parse_args(argv)
    terminate_as_interrupt()
    try:
        code = int(args.func(args))
        _settled(argv)
        return code
    except (PipelineError, ModelError) as exc:
        _settled(argv)
        print(f"pipeline {args.command}: error: {exc}", file=sys.stderr)
        return int(getattr(exc, "exit_code", EXIT_USER_ERROR))
    except BrokenPipeError:  # the reader went away (`pipeline list | head`): not an error
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        _settled(argv)
        where = f"{exc.filename}: " if exc.filename else ""
        left = _kept(exc, "nothing was replaced")
        print(f"pipeline {args.command}: error: {where}{exc.strerror or exc}; {left}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        _settled(argv)
        from .atomic import remove_own_temporaries

        # what an interrupt between the making of a temporary and the code that would remove
        # it left (every other is removed where it was made)
        remove_own_temporaries()
        signum = exc.signum if isinstance(exc, Interrupted) else 2
        name = "SIGTERM" if signum == 15 else "interrupted"
        print(f"pipeline {args.command}: {name}; {_kept(exc, 'earlier results left untouched')}", file=sys.stderr)
        return 128 + signum


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
