"""Units met at the edges (data files, display), converted to SI once, on loading.

``to_si(value, unit)`` returns (value in SI, SI unit). Unknown units are an error: a unit this
table does not hold is never guessed.
"""

from __future__ import annotations

import functools

__all__ = [
    "UNITS",
    "to_si",
    "MMHG_PA",
    "unit_of_column",
    "is_pressure",
    "DATUMS",
    "NAME_UNITS",
    "split_column",
    "same_dimension",
    "units_of_dimension",
]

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
    "ml/min": (1e-6 / 60.0, "m^3/s"),
    "m^3": (1.0, "m^3"),
    "ml": (1e-6, "m^3"),
    "%": (1e-2, "-"),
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


#: the unit a column name a user writes ends with (``p_in_mmhg``, ``flow_ml_s``,
#: ``time_s``), longest suffix first (``flow_mid_m3_s`` is m^3/s, not s). The one table of
#: names: data files, boundary tables and the run files' own SI columns read it.
NAME_UNITS = (
    ("_dyn_cm2", "dyn/cm^2"),
    ("_l_min", "l/min"),
    ("_ml_min", "ml/min"),
    ("_m3_s", "m^3/s"),
    ("_ml_s", "ml/s"),
    ("_cm_s", "cm/s"),
    ("_m_s", "m/s"),
    ("_pa_s", "Pa*s"),
    ("_mmhg", "mmHg"),
    ("_kpa", "kPa"),
    ("_pa", "Pa"),
    ("_ml", "ml"),
    ("_m3", "m^3"),
    ("_mm", "mm"),
    ("_cm", "cm"),
    ("_ms", "ms"),
    ("_hz", "Hz"),
    ("_s", "s"),
    ("_m", "m"),
)


@functools.lru_cache(maxsize=4096)
def split_column(column: str) -> tuple[str, str | None]:
    """(the name without its unit, the unit of :data:`UNITS`) of a column whose name ends
    with a unit (``pressure_mmhg`` → ("pressure", "mmHg")); (column, None) otherwise."""
    for suffix, unit in NAME_UNITS:
        if column.lower().endswith(suffix) and len(column) > len(suffix):
            return column[: -len(suffix)], unit
    return column, None


def same_dimension(unit: str, other: str) -> bool:
    """Whether two units of :data:`UNITS` measure the same dimension (same SI unit)."""
    return unit in UNITS and other in UNITS and UNITS[unit][1] == UNITS[other][1]


def units_of_dimension(si: str) -> list[str]:
    """The units of the table that convert to the SI unit ``si`` (for error messages)."""
    return [u for u, (_, s) in UNITS.items() if s == si]


def unit_of_column(column: str) -> str:
    """The SI unit of a column whose name carries it in SI (``eta_mid_m`` → ``m``,
    ``flow_mid_m3_s`` → ``m^3/s``, ``pressure_mid_pa`` → ``Pa``); "-" for a dimensionless or
    unknown one, or a name in a unit that is not SI. The one unit table of the recordings,
    the report and the metrics."""
    _, unit = split_column(column)
    if unit is None or UNITS[unit][0] != 1.0:
        return "-"
    return UNITS[unit][1]
