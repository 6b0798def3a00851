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

from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import SimulationConfig, config_from_dict, load_config
from .model import SimulationResult, make_simulation
from .runfolder import derived_quantities, read_csv
from .runfolder import write_simulation as write_result

__all__ = ["simulate", "Result", "write_result", "read_csv", "derived_quantities"]


@dataclass
class Result:
    """What :func:`simulate` returns: the probes and the mid-tube profiles as pandas
    DataFrames, every array of the model's result beside them (``arrays``, and as
    attributes: ``res.r_m``, ``res.vz_mid_m_s``, ``res.field_time_s`` …). Units are in the
    column names, SI throughout; pressures relative to p_ref.

    Attributes
    ----------
    arrays : SimulationResult
        The model's arrays (:class:`pipeline.model.SimulationResult`).
    config : SimulationConfig
        The resolved configuration that ran.
    """

    arrays: SimulationResult
    config: SimulationConfig

    @property
    def probes(self):
        """The probes (``eta_mid_m``, ``pressure_mid_pa``, ``flow_mid_m3_s``, …) as a DataFrame
        indexed by ``time_s`` [s]."""
        import pandas as pd

        cols = {c: v for c, v in self.arrays.probes.items() if c != "time_s"}
        return pd.DataFrame(cols, index=pd.Index(self.arrays.time_s, name="time_s"))

    @property
    def profiles(self):
        """The mid-tube profiles in long form: ``time_s, r_m, vz_m_s, vr_m_s`` [s, m, m/s]."""
        import pandas as pd

        a = self.arrays
        nt, nr = a.vz_mid_m_s.shape
        return pd.DataFrame(
            {
                "time_s": np.repeat(a.time_s, nr),
                "r_m": np.tile(a.r_m, nt) if a.r_mid_m is None else a.r_mid_m.ravel(),
                "vz_m_s": a.vz_mid_m_s.ravel(),
                "vr_m_s": a.vr_mid_m_s.ravel(),
            }
        )

    @property
    def time_s(self) -> np.ndarray:
        """The output times [s]."""
        return self.arrays.time_s

    def __getattr__(self, name: str) -> Any:
        return getattr(self.arrays, name)


def _as_config(config) -> SimulationConfig:
    if isinstance(config, SimulationConfig):
        return config
    if isinstance(config, dict):
        return config_from_dict(config)
    return load_config(config)


def simulate(config, progress=None) -> Result:
    """Run the simulation a configuration describes.

    Parameters
    ----------
    config : SimulationConfig, dict or path
        A resolved configuration, a dict of TOML sections, or a TOML file.
    progress : callable, optional
        Called with the fraction done.

    Returns
    -------
    Result
        The probes and profiles as DataFrames, the model's arrays beside (SI units).
    """
    cfg = _as_config(config)
    return Result(make_simulation(cfg.problem, cfg.numerics, cfg.options).run(progress=progress), cfg)
