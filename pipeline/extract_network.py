"""Extractors of network runs (issue 19): numbers an experiment judges of a
:class:`~pipeline.model.network_simulation.NetworkResult` (``ctx.results[sim]`` with
``vessels[name].probes`` and ``vessels[name].segment.parent``), registered in
:data:`pipeline.extract.EXTRACTORS`.

* ``junction_mass_balance``: at every junction (a vessel and its daughters) and every output
  time of the judged cycle, |Q_out(parent) − Σ Q_in(daughters)|, the largest over the network
  relative to the largest inflow at the root [-]. The junction of the discrete scheme conserves
  the flow through the end sections exactly, so this verifies that (to round-off) on the whole
  tree, and that the per-vessel probes are the ones the model solved.
"""

from __future__ import annotations

import numpy as np

from .metrics import last_period

__all__ = ["junction_mass_balance", "NETWORK_EXTRACTORS", "junction_imbalance"]


def junction_imbalance(vessels) -> dict[str, np.ndarray]:
    """Q_out(parent) − Σ Q_in(daughters) [m³/s] at every junction, by parent, at every output
    time (``vessels``: name -> an object with ``probes`` and ``segment.parent``)."""
    daughters: dict[str, list[str]] = {}
    for name, v in vessels.items():
        parent = v.segment.parent
        if parent is not None:
            daughters.setdefault(parent, []).append(name)
    return {
        p: vessels[p].probes["flow_outlet_m3_s"] - sum(vessels[d].probes["flow_inlet_m3_s"] for d in ds)
        for p, ds in daughters.items()
    }


def junction_mass_balance(ctx, sim):
    """The largest junction imbalance over the judged cycle, relative to the largest |inflow| [-]."""
    res = ctx.results[sim]
    period = res.periodicity.get("period_s") or res.numerics.duration_s
    sel = last_period(res.time_s, period)
    root = next(v for v in res.vessels.values() if v.segment.parent is None)
    scale = float(np.abs(root.probes["flow_inlet_m3_s"][sel]).max())
    imbalance = junction_imbalance(res.vessels)
    if not imbalance:  # a single vessel has no junction
        return 0.0, "-"
    worst = max(float(np.abs(e[sel]).max()) for e in imbalance.values())
    return worst / scale, "-"


NETWORK_EXTRACTORS = {f.__name__: f for f in (junction_mass_balance,)}
