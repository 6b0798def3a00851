"""Run one simulation: the ``pipeline simulate`` stage (its files are written by
:func:`pipeline.runfolder.write_simulation`, re-exported here as ``write_result``).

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

from .config import SimulationConfig, config_from_dict, load_config
from .model import Simulation, SimulationResult
from .runfolder import derived_quantities, read_csv
from .runfolder import write_simulation as write_result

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
