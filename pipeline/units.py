"""Units met at the edges (data files, display), converted to SI once, on loading.

``to_si(value, unit)`` returns (value in SI, SI unit). Unknown units are an error: a unit this
table does not hold is never guessed.
"""

from __future__ import annotations

__all__ = ["UNITS", "to_si", "MMHG_PA", "unit_of_column", "is_pressure", "DATUMS"]

MMHG_PA = 133.322387415  # 1 mmHg [Pa] (conventional millimetre of mercury)

#: unit -> (factor to SI, SI unit)
UNITS: dict[str, tuple[float, str]] = {
    "-": (1.0, "-"),
    "m": (1.0, "m"),
    "cm": (1e-2, "m"),
    "mm": (1e-3, "m"),
    "s": (1.0, "s"),
    "ms": (1e-3, "s"),
    "Hz": (1.0, "Hz"),
    "Pa": (1.0, "Pa"),
    "kPa": (1e3, "Pa"),
    "mmHg": (MMHG_PA, "Pa"),
    "dyn/cm^2": (0.1, "Pa"),
    "Pa*s": (1.0, "Pa*s"),
    "mPa*s": (1e-3, "Pa*s"),
    "dyn*s/cm^2": (0.1, "Pa*s"),
    "Pa*s/m": (1.0, "Pa*s/m"),
    "kg/m^3": (1.0, "kg/m^3"),
    "g/cm^3": (1e3, "kg/m^3"),
    "m/s": (1.0, "m/s"),
    "cm/s": (1e-2, "m/s"),
    "m^3/s": (1.0, "m^3/s"),
    "ml/s": (1e-6, "m^3/s"),
    "Pa*s/m^3": (1.0, "Pa*s/m^3"),
    "m^3/Pa": (1.0, "m^3/Pa"),
    "l/min": (1e-3 / 60.0, "m^3/s"),
}


#: how a pressure is measured (``datum`` of a dataset column or fact row). The simulation
#: writes every pressure relative to its configuration's ``reference_pressure_pa`` (a pressure
#: on the gauge scale: the pressure at which the wall has its reference radius R).
DATUMS: dict[str, str] = {
    "gauge": "against atmosphere (a catheter's or cuff's reading; what clinical and benchmark "
    "data call absolute): compared with the simulated pressure plus reference_pressure_pa",
    "reference": "relative to the simulation's reference_pressure_pa, as the simulation writes it",
    "difference": "a difference of two pressures (a drop, a pulse pressure): no datum",
}


def is_pressure(unit: str) -> bool:
    """Whether ``unit`` (a key of :data:`UNITS`) measures a pressure (SI unit Pa)."""
    return unit in UNITS and UNITS[unit][1] == "Pa"


def to_si(value: float, unit: str) -> tuple[float, str]:
    """Convert ``value`` in ``unit`` to SI; raise KeyError for an unknown unit."""
    factor, si = UNITS[unit]
    return value * factor, si


#: the SI unit a column name ends with, longest suffix first (``flow_mid_m3_s`` is m^3/s, not s)
COLUMN_SUFFIXES = (
    ("_m3_s", "m^3/s"),
    ("_m_s", "m/s"),
    ("_pa_s", "Pa*s"),
    ("_pa", "Pa"),
    ("_s", "s"),
    ("_m", "m"),
)


def unit_of_column(column: str) -> str:
    """The SI unit of a column whose name carries it (``eta_mid_m`` → ``m``, ``flow_mid_m3_s``
    → ``m^3/s``, ``pressure_mid_pa`` → ``Pa``); "-" for a dimensionless or unknown one. The
    one unit table of the recordings, the report and the metrics."""
    for suffix, unit in COLUMN_SUFFIXES:
        if column.endswith(suffix):
            return unit
    return "-"
