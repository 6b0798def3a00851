"""Run one simulation: the ``pipeline simulate`` stage. Its files are written by
:mod:`pipeline.run_writer` (``write_result`` of a finished in-memory result;
``run_simulation`` streams them as the run goes); the formats are in docs/formats.md:

``probes.parquet``, ``profiles_mid.parquet``
    The probes at every output time and the mid-tube profiles in long form (Parquet).
``fields.nc``
    η(z, t) at every output time and the full fields at the field times (netCDF, named
    coordinates and units; :func:`open_fields` gives a labelled xarray Dataset).
``config.resolved.toml``, ``summary.json``
    The configuration with every default filled in, and the derived parameters, numerics,
    periodicity, warnings and timings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import (
    NetworkConfig,
    SimulationConfig,
    config_from_dict,
    is_network,
    load_any_config,
    network_config_from_dict,
)
from .model import NetworkResult, SimulationResult, make_network_simulation, make_simulation
from .run_writer import derived_quantities, run_simulation
from .run_writer import write_simulation as write_result
from .runfolder import open_fields, read_simulation_tables
from .tables import read_csv, read_table

__all__ = [
    "simulate",
    "Result",
    "NetworkRun",
    "write_result",
    "run_simulation",
    "open_fields",
    "read_probes",
    "read_table",
    "read_csv",
    "read_simulation_tables",
    "derived_quantities",
]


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
    config: SimulationConfig | NetworkConfig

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


@dataclass
class NetworkRun:
    """What :func:`simulate` returns for a network: ``vessels[name]`` is the :class:`Result`
    of that vessel (``res.vessels["aorta"].probes`` is the DataFrame a single vessel gives),
    the network's arrays (``arrays``, a :class:`pipeline.model.NetworkResult`) beside."""

    arrays: NetworkResult
    config: NetworkConfig

    @property
    def vessels(self) -> dict[str, Result]:
        return {name: Result(v, self.config) for name, v in self.arrays.vessels.items()}  # type: ignore[arg-type]

    def __getattr__(self, name: str) -> Any:
        return getattr(self.arrays, name)


def _as_config(config) -> SimulationConfig | NetworkConfig:
    if isinstance(config, (SimulationConfig, NetworkConfig)):
        return config
    if isinstance(config, dict):
        return network_config_from_dict(config) if is_network(config) else config_from_dict(config)
    return load_any_config(config)


def simulate(config, progress=None) -> Result | NetworkRun:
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
    if isinstance(cfg, NetworkConfig):
        sim = make_network_simulation(
            cfg.problem, cfg.numerics, cfg.cells, cfg.options, cfg.periodic_solution, cfg.radial_nodes
        )
        return NetworkRun(sim.run(progress=progress), cfg)
    return Result(make_simulation(cfg.problem, cfg.numerics, cfg.options).run(progress=progress), cfg)


def read_probes(folder):
    """The probes of a simulation folder as a DataFrame indexed by ``time_s`` [s] (units in
    the column names)."""
    import pandas as pd

    cols, _ = read_simulation_tables(folder)
    t = cols.pop("time_s")
    return pd.DataFrame(cols, index=pd.Index(t, name="time_s"))
