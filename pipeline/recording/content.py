"""What a recording shows of a run folder: the probes it records (the folder is read by
:func:`pipeline.runfolder.load_run`, re-exported here).

Everything is SI, as in the run files; display scalings (mm/s for the radial velocity, r/R
for profiles) are applied by the writers and named in their paths.
"""

from __future__ import annotations

from ..runfolder import MeasuredSeries, Reference, RunContent, SimulatedRun, load_run

__all__ = ["SimulatedRun", "Reference", "MeasuredSeries", "RunContent", "load_run", "PROBES_RECORDED"]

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
