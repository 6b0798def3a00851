"""A site of a network run seen as a single vessel's result, for the stages that compare one
vessel's probes (extractors, the aligned benchmark cycles).

A candidate label ``"<simulation>/<vessel>"`` is that vessel's probes as they are (its
midpoint in the ``*_mid_*`` columns); ``"<simulation>/<vessel>@outlet"`` (or ``@inlet``) puts
the vessel's outlet (inlet) probes in the ``*_mid_*`` columns, e.g. the junction of a
bifurcation as the parent's outlet. A plain label is the simulation itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["VesselSite", "resolve", "site_probes", "SITES"]

SITES = ("mid", "inlet", "outlet")
#: the columns a site moves into the mid-vessel names
_MOVED = (("eta_{}_m", "eta_mid_m"), ("pressure_{}_pa", "pressure_mid_pa"), ("flow_{}_m3_s", "flow_mid_m3_s"))


def site_probes(probes: dict[str, Any], site: str, radius_m: float | None = None) -> dict[str, Any]:
    """A vessel's probes with those of ``site`` ("inlet", "mid" or "outlet") in the ``*_mid_*``
    columns (and ``diameter_mid_m`` from ``radius_m`` [m], the radius there, when given)."""
    if site not in SITES:
        raise ValueError(f"site {site!r} is not one of {list(SITES)}")
    out = dict(probes)
    if site != "mid":
        for src, dst in _MOVED:
            out[dst] = np.asarray(probes[src.format(site)])
        if radius_m is not None:
            out["diameter_mid_m"] = 2.0 * (radius_m + out["eta_mid_m"])
    return out


@dataclass
class VesselSite:
    """One vessel of a network result at one site, with the attributes of a single vessel's
    result that the comparisons read (``time_s``, ``probes``, ``problem``, ``numerics``,
    ``periodicity``)."""

    network: Any
    vessel: str
    site: str = "mid"

    def __post_init__(self) -> None:
        if self.site not in SITES:
            raise ValueError(f"site {self.site!r} is not one of {list(SITES)}")
        self._v = self.network.vessels[self.vessel]  # KeyError: an unknown vessel
        self.probes = site_probes(self._v.probes, self.site, None if self.site == "mid" else self._radius())

    def _radius(self) -> float:
        seg = self._v.segment
        return seg.vessel.radius_m if self.site == "inlet" else seg.radius_out_m

    @property
    def time_s(self) -> np.ndarray:
        return self._v.time_s

    @property
    def problem(self):
        """The network's problem, whose ``vessel`` is this vessel's (its p_ref, its radius)."""
        return _SiteProblem(self.network.problem, self._v.segment.vessel)

    @property
    def numerics(self):
        return self.network.numerics

    @property
    def periodicity(self) -> dict:
        return self.network.periodicity


@dataclass
class _SiteProblem:
    network: Any
    vessel: Any

    @property
    def period_s(self):
        return self.network.period_s


def resolve(results: dict[str, Any], label: str):
    """The result a candidate label names (module docstring); KeyError if none."""
    if label in results:
        return results[label]
    sim, _, rest = label.partition("/")
    if not rest or sim not in results or not hasattr(results[sim], "vessels"):
        raise KeyError(label)
    vessel, _, site = rest.partition("@")
    try:
        return VesselSite(results[sim], vessel, site or "mid")
    except ValueError:
        raise KeyError(label) from None
