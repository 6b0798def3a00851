"""What a recording shows, read from a run folder: the neutral description both writers use.

Everything is SI, as in the run files; display scalings (normalised loops, mm/s for the
radial velocity, r/R for profiles) are applied by the writers and named in their paths.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..metrics import last_period
from ..runs import read_csv
from ..units import unit_of_column

__all__ = ["SimulatedRun", "Reference", "RunContent", "load_run", "PROBES_RECORDED"]

#: probe columns recorded as time series: (column, quantity group)
PROBES_RECORDED = (
    ("pressure_inlet_pa", "pressure"),
    ("pressure_mid_pa", "pressure"),
    ("pressure_outlet_pa", "pressure"),
    ("pressure_drop_pa", "pressure_drop"),
    ("diameter_mid_m", "diameter"),
    ("eta_mid_m", "displacement"),
    ("flow_mid_m3_s", "flow"),
    ("vz_axis_mid_m_s", "axial_velocity"),
)


@dataclass
class SimulatedRun:
    """One simulation of the run, as written by ``pipeline simulate``."""

    label: str
    time_s: np.ndarray
    probes: dict[str, np.ndarray]
    r_m: np.ndarray
    vz_mid_m_s: np.ndarray  # (n_t, n_r)
    vr_mid_m_s: np.ndarray
    z_m: np.ndarray
    eta_zt_m: np.ndarray  # (n_t, n_z + 1)
    radius_m: float
    thickness_m: float
    period_s: float

    def last_cycle(self) -> np.ndarray:
        return last_period(self.time_s, self.period_s)

    def in_last_cycle(self, t_s: np.ndarray) -> np.ndarray:
        """Times of a measured cycle (read modulo the period) placed in the last simulated cycle [s]."""
        return self.time_s[-1] - self.period_s + np.mod(t_s, self.period_s)


@dataclass
class Reference:
    """A reported or measured number drawn beside a simulated series."""

    name: str
    value: float
    unit: str
    kind: str
    source: str
    simulation: str
    column: str


@dataclass
class MeasuredSeries:
    """A time series of a dataset drawn beside the simulations: measured, digitised,
    reconstructed, or computed by another model (kind "simulated", with its ``model``)."""

    name: str
    time_s: np.ndarray
    values: np.ndarray
    column: str
    kind: str
    source: str
    model: str | None = None
    simulation: str | None = None  # the simulation it is placed beside (its last cycle)

    @property
    def group(self) -> str:
        """"reference" for the results of another model, "measured" otherwise."""
        return "reference" if self.kind == "simulated" else "measured"


@dataclass
class RunContent:
    """Everything a recording of one experiment run holds."""

    experiment: str
    run_id: str
    folder: Path
    metrics: dict
    simulations: dict[str, SimulatedRun]
    references: list[Reference] = field(default_factory=list)
    measured: list[MeasuredSeries] = field(default_factory=list)


def _period(folder: Path, cfg: dict) -> float:
    """The forcing's period, as the simulation wrote it (else the duration)."""
    try:
        period = json.loads((folder / "summary.json").read_text())["periodicity"]["period_s"]
    except (FileNotFoundError, KeyError, TypeError, json.JSONDecodeError):
        period = None
    return float(period) if period else float(cfg["numerics"]["duration_s"])


def _load_sim(folder: Path, label: str) -> SimulatedRun:
    cfg = tomllib.loads((folder / "config.resolved.toml").read_text())
    cols = read_csv(folder / "probes.csv")
    prof = read_csv(folder / "profiles_mid.csv")
    fields = np.load(folder / "fields.npz")
    t = cols["time_s"]
    nt = t.size
    r = fields["r_m"]
    cols["pressure_drop_pa"] = cols["pressure_inlet_pa"] - cols["pressure_outlet_pa"]
    return SimulatedRun(
        label=label,
        time_s=t,
        probes=cols,
        r_m=r,
        vz_mid_m_s=prof["vz_m_s"].reshape(nt, r.size),
        vr_mid_m_s=prof["vr_m_s"].reshape(nt, r.size),
        z_m=fields["z_m"],
        eta_zt_m=fields["eta_zt_m"],
        radius_m=float(cfg["vessel"]["radius_m"]),
        thickness_m=float(cfg["vessel"]["wall_thickness_m"]),
        period_s=_period(folder, cfg),
    )


def load_run(folder: str | Path) -> RunContent:
    """Read a finished experiment folder (``runs/<experiment>``)."""
    folder = Path(folder)
    mpath = folder / "metrics.json"
    try:
        doc = json.loads(mpath.read_text())
        run_info = json.loads((folder / "run.json").read_text())
    except FileNotFoundError as exc:
        raise ConfigError(folder, "files", exc.filename, "a finished run folder (metrics.json, run.json)") from None
    sims = {label: _load_sim(folder / label, label) for label in sorted(doc["configurations"])}
    refs = []
    specs = {m["id"]: m for m in doc["metrics"]}
    for mid, m in specs.items():
        ref = m.get("reference")
        col = (m.get("args") or {}).get("column")
        # drawn beside a probe only when it is a value of that probe (same unit), not e.g. a lag
        if ref and col and m.get("simulation") in sims and ref["unit"] == m["unit"] == unit_of_column(col):
            refs.append(Reference(mid, ref["value"], ref["unit"], ref["kind"], ref["source"], m["simulation"], col))
    measured = []
    info = run_info.get("measured", {})
    for key, meta in sorted(info.items()):
        data = np.genfromtxt(folder / "measured" / f"{key}.csv", delimiter=",", names=True)
        t = np.asarray(data["time_s"], dtype=float)
        for col in data.dtype.names or ():
            if col != "time_s":
                kind = meta["kinds"].get(col, "measured")
                measured.append(
                    MeasuredSeries(
                        f"{key}/{col}",
                        t,
                        np.asarray(data[col], float),
                        col,
                        kind,
                        meta["citation"],
                        meta.get("model"),
                        meta.get("simulation"),
                    )
                )
    return RunContent(doc["experiment"], run_info["run_id"], folder, doc, sims, refs, measured)
