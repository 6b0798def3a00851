"""Run one simulation and write its files: the ``pipeline simulate`` stage.

Files written to the output directory (atomically: all or nothing):

``probes.csv``
    One row per output time, from t = 0: the columns of
    :func:`pipeline.model.observe.probe_columns` (pressures relative to p_ref).
``profiles_mid.csv``
    Long form ``time_s, r_m, vz_m_s, vr_m_s`` at z = L/2, every output time, r = 0 .. R.
``fields.npz``
    Full fields at the field times (see :class:`~pipeline.model.SimulationResult`), and
    η(z, t) at every output time (``output_time_s``, ``eta_zt_m``).
``config.resolved.toml``
    The configuration with every default filled in; tables are copied beside it, so
    ``pipeline simulate DIR/config.resolved.toml --out ...`` repeats the run.
``summary.json``
    Derived parameters, numerics, the periodicity of the last cycle (cycles run, its change
    from the cycle before), warnings, timings and versions.
"""

from __future__ import annotations

import json
import math
import platform
import shutil
import sys
from pathlib import Path

import numpy as np

from . import __version__
from .atomic import atomic_directory
from .config import SimulationConfig, config_from_dict, load_config, resolved_sections, to_toml
from .model import Simulation, SimulationResult
from .model import parameters as par

__all__ = ["simulate", "write_result", "read_csv", "derived_quantities"]


def _as_config(config) -> SimulationConfig:
    if isinstance(config, SimulationConfig):
        return config
    if isinstance(config, dict):
        return config_from_dict(config)
    return load_config(config)


def simulate(config, progress=None) -> SimulationResult:
    """Run the simulation a configuration describes.

    Parameters
    ----------
    config : SimulationConfig, dict or path
        A resolved configuration, a dict of TOML sections, or a TOML file.
    progress : callable, optional
        Called with the fraction done.

    Returns
    -------
    SimulationResult
        Arrays in SI units (see its docstring).
    """
    cfg = _as_config(config)
    return Simulation(cfg.problem, cfg.numerics, cfg.options).run(progress=progress)


def derived_quantities(cfg: SimulationConfig) -> dict[str, float]:
    """The derived parameters of §2–§4 for a configuration, keys carrying units."""
    v, f = cfg.problem.vessel, cfg.problem.fluid
    shell = v.shell
    scale = cfg.problem.pressure_scale_pa or 1.0
    f0 = min(
        (w.spectrum()[0][0] for w in (cfg.problem.inlet, cfg.problem.outlet) if len(w.spectrum()[0])),
        default=1.0,
    )
    return {
        "C0_pa_m": shell.C0,
        "C1_pa_m": shell.C1,
        "C2_pa_m3": shell.C2,
        "D0_pa_s_m": shell.D0,
        "D1_pa_s_m": shell.D1,
        "D2_pa_s_m3": shell.D2,
        "cv_pa_s": v.cv_pa_s,
        "wave_speed_m_s": par.wave_speed_m_s(v, f),
        "omega_3_21_1_s": par.omega_energy_1_s(v, f),
        "omega_4_3_1_s": par.omega_scaling_1_s(v, f),
        "epsilon": v.aspect_ratio,
        "pressure_scale_pa": scale,
        "delta": par.displacement_ratio(v, scale),
        "velocity_scale_m_s": par.velocity_scale_m_s(v, f, scale),
        "reynolds_0": par.reynolds_0(v, f, scale),
        "strouhal_0": par.strouhal_0(v, f, scale),
        "womersley_fundamental": par.womersley_number(v, f, float(f0)),
        "max_frequency_hz": cfg.problem.max_frequency_hz,
    }


def _write_csv(path: Path, columns: list[str], data: np.ndarray) -> None:
    """Columns of doubles as CSV, each in its shortest form that reads back to the same
    double (orjson's, in C): the files hold the results exactly (recordings and reports are
    built from them)."""
    import orjson

    body = orjson.dumps(np.ascontiguousarray(data, dtype=float), option=orjson.OPT_SERIALIZE_NUMPY)
    with open(path, "wb") as fh:
        fh.write((",".join(columns) + "\n").encode())
        if data.shape[0]:
            # [[a,b],[c,d]] -> a,b\nc,d\n
            fh.write(body[2:-2].replace(b"],[", b"\n") + b"\n")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The columns of a numeric CSV as this module writes it (a header line, then rows of
    doubles): parsed in C by orjson, exactly. Raises ValueError on anything else."""
    import orjson

    with open(path, "rb") as fh:
        header = fh.readline().decode().strip().split(",")
        body = fh.read().strip()
    if not body:
        return {c: np.zeros(0) for c in header}
    data = np.array(orjson.loads(b"[[" + body.replace(b"\n", b"],[") + b"]]"), dtype=float)
    if data.ndim != 2 or data.shape[1] != len(header):
        raise ValueError(f"{path}: expected {len(header)} numeric columns in every row")
    return {c: data[:, i] for i, c in enumerate(header)}


def write_result(result: SimulationResult, cfg: SimulationConfig, out_dir: str | Path) -> Path:
    """Write the files of a finished run to ``out_dir`` (replacing it only when complete)."""
    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        columns = list(result.probes)
        _write_csv(tmp / "probes.csv", columns, np.column_stack([result.probes[c] for c in columns]))
        nt, nr = result.vz_mid_m_s.shape
        long = np.column_stack(
            [
                np.repeat(result.time_s, nr),
                np.tile(result.r_m, nt),
                result.vz_mid_m_s.ravel(),
                result.vr_mid_m_s.ravel(),
            ]
        )
        _write_csv(tmp / "profiles_mid.csv", ["time_s", "r_m", "vz_m_s", "vr_m_s"], long)
        np.savez_compressed(
            tmp / "fields.npz",
            time_s=result.field_time_s,
            z_m=result.z_m,
            zc_m=result.zc_m,
            r_m=result.r_m,
            eta_m=result.eta_field_m,
            pressure_pa=result.pressure_field_pa,
            vz_m_s=result.vz_field_m_s,
            vr_m_s=result.vr_field_m_s,
            output_time_s=result.time_s,
            eta_zt_m=result.eta_zt_m,
        )
        names = {}
        for side, spec in (("inlet", cfg.inlet), ("outlet", cfg.outlet)):
            if spec.file is not None:
                names[side] = f"{side}.csv"
                shutil.copyfile(spec.file, tmp / names[side])
        header = f"Resolved configuration written by pipeline {__version__}"
        if cfg.source is not None:
            header += f" from {cfg.source}"
        (tmp / "config.resolved.toml").write_text(to_toml(resolved_sections(cfg, names), header), encoding="utf-8")
        summary = {
            "pipeline_version": __version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "derived": {k: (v if math.isfinite(v) else None) for k, v in derived_quantities(cfg).items()},
            "numerics": resolved_sections(cfg, names)["numerics"],
            "steps": result.steps,
            "wall_time_s": result.wall_time_s,
            "periodicity": result.periodicity,
            "warnings": result.warnings,
            "tables_sha256": {
                s: spec.sha256 for s, spec in (("inlet", cfg.inlet), ("outlet", cfg.outlet)) if spec.sha256
            },
            "command": " ".join(["pipeline"] + sys.argv[1:]) if sys.argv and "pipeline" in sys.argv[0] else None,
        }
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return out
