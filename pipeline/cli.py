"""Command line: ``pipeline simulate CONFIG --out DIR`` and ``pipeline run``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import EXIT_USER_ERROR, PipelineError
from .model.errors import ModelError
from .progress import Progress

__all__ = ["main"]

PROJECT_ROOT = Path(__file__).resolve().parent.parent


def _simulate(config: Path, out: Path, quiet: bool) -> Path:
    from .config import load_config
    from .runs import simulate, write_result

    cfg = load_config(config)
    bar = Progress(f"simulate {config.name}")
    try:
        result = simulate(cfg, progress=bar)
    finally:
        bar.close()
    write_result(result, cfg, out)
    if not quiet:
        print(
            f"{config}: {result.steps} steps ({cfg.numerics.axial_cells} x {cfg.numerics.radial_nodes} grid, "
            f"dt = {cfg.numerics.time_step_s:.4g} s) in {result.wall_time_s:.2f} s -> {out}"
        )
    return out


def cmd_simulate(args: argparse.Namespace) -> int:
    _simulate(Path(args.config), Path(args.out), args.quiet)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """Run every shipped simulation configuration (or those named) into runs/<name>/."""
    root = Path(args.root)
    configs = sorted((root / "experiments" / "simulations").glob("*.toml"))
    if args.names:
        by_name = {c.stem: c for c in configs}
        missing = [n for n in args.names if n not in by_name]
        if missing:
            raise PipelineError(f"unknown experiment {missing[0]!r}: expected one of {sorted(by_name)}")
        configs = [by_name[n] for n in args.names]
    if not configs:
        raise PipelineError(f"{root / 'experiments' / 'simulations'}: no *.toml simulation found")
    for c in configs:
        _simulate(c, Path(args.runs) / c.stem, args.quiet)
    return 0


def cmd_dataset_checksums(args: argparse.Namespace) -> int:
    """Refresh the SHA-256 checksums of a dataset's manifest after a deliberate edit."""
    from .datasets import DATASETS_DIR, update_checksums

    for rel, digest in update_checksums(args.name, Path(args.root) if args.root else DATASETS_DIR).items():
        print(f"{args.name}/{rel}: {digest}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pipeline", description=__doc__)
    p.add_argument("--version", action="version", version=f"pipeline {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="run one simulation configuration")
    s.add_argument("config", help="simulation configuration (TOML)")
    s.add_argument("--out", required=True, help="output directory (replaced only when the run completes)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_simulate)
    r = sub.add_parser("run", help="run every shipped experiment end to end")
    r.add_argument("names", nargs="*", help="experiment names (default: all)")
    r.add_argument("--root", default=str(PROJECT_ROOT), help="project root holding experiments/")
    r.add_argument("--runs", default="runs", help="output folder (default: runs)")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_run)
    d = sub.add_parser("dataset-checksums", help="rewrite a dataset manifest's checksums after editing its files")
    d.add_argument("name", help="dataset folder name under datasets/")
    d.add_argument("--root", default=None, help="datasets folder (default: the project's datasets/)")
    d.set_defaults(func=cmd_dataset_checksums)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for a user error, with one line on stderr)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (PipelineError, ModelError) as exc:
        print(f"pipeline {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"pipeline {args.command}: interrupted; earlier results left untouched", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
