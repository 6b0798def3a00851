"""What a recording shows of a run folder: the probes it records (the folder is read by
:func:`pipeline.runfolder.load_run`, re-exported here).

Everything is SI, as in the run files; display scalings (mm/s for the radial velocity, r/R
for profiles) are applied by the writers and named in their paths.
"""

from __future__ import annotations

from ..runfolder import MeasuredSeries, Reference, RunContent, SimulatedRun, load_run
from ..units import MMHG_PA

__all__ = ["SimulatedRun", "Reference", "MeasuredSeries", "RunContent", "load_run", "PROBES_RECORDED", "DISPLAY"]

#: probe columns recorded as time series: (column, quantity group)
PROBES_RECORDED = (
    ("pressure_inlet_pa", "pressure"),
    ("pressure_mid_pa", "pressure"),
    ("pressure_outlet_pa", "pressure"),
    ("pressure_drop_pa", "pressure_drop"),
    ("diameter_mid_m", "diameter"),
    ("eta_mid_m", "displacement"),
    ("flow_inlet_m3_s", "flow"),
    ("flow_mid_m3_s", "flow"),
    ("flow_outlet_m3_s", "flow"),
    ("vz_axis_mid_m_s", "axial_velocity"),
)

#: the units a reader uses, per quantity: (unit, factor from SI). The Rerun views show these;
#: the MCAP file keeps SI (its channels name their unit)
DISPLAY = {
    "pressure": ("mmHg", 1.0 / MMHG_PA),
    "pressure_drop": ("mmHg", 1.0 / MMHG_PA),
    "diameter": ("mm", 1e3),
    "displacement": ("mm", 1e3),
    "flow": ("ml/s", 1e6),
    "axial_velocity": ("m/s", 1.0),
}
