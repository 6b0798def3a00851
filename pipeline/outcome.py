"""The outcome of one experiment: what the validation stage produces and the later stages
(run folder, recordings, report) read. Its own module so that those stages depend on it and
not on each other."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .config import NetworkConfig, SimulationConfig
from .datasets import Dataset
from .experiments import Experiment

if TYPE_CHECKING:  # the network modules load only for a network's run
    from .model import NetworkResult, SimulationResult

__all__ = ["ExperimentRun"]


@dataclass
class ExperimentRun:
    """The outcome of one experiment (what later stages record and report)."""

    experiment: Experiment
    configs: dict[str, SimulationConfig | NetworkConfig]
    results: dict[str, SimulationResult | NetworkResult]
    datasets: dict[str, Dataset]
    calibration: dict[str, Any]
    metrics: list[dict[str, Any]]
    provenance: dict[str, Any]
    timings_s: dict[str, float] = field(default_factory=dict)
    aligned: dict = field(default_factory=dict)
