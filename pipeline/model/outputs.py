"""Where a run's outputs go as it runs: the boundary between the solver and what keeps or
writes its results.

:meth:`Simulation.run <pipeline.model.simulation.Simulation.run>` hands every block of output
levels to a :class:`RunOutput` the moment it is observed, and every full field at a field
time. The default, :class:`MemoryOutput`, keeps them all and gives the arrays of a
:class:`~pipeline.model.simulation.SimulationResult` (what experiments compare); a writer of
files (``pipeline.run_writer``) streams them to disk, so memory does not grow with the
duration. The run itself keeps only a :class:`Tail` — the last two periods — to judge
periodicity and the regime.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["OutputLayout", "OutputBlock", "RunOutput", "MemoryOutput", "DiscardOutput", "Tail"]


@dataclass(frozen=True)
class OutputLayout:
    """What every block of a run holds, known before the first.

    Attributes
    ----------
    columns : tuple of str
        The probe columns (units in the names), ``time_s`` first.
    r_m : ndarray (N_r,)
        Radial nodes [m] (of the free-boundary formulation: ξ_i R).
    z_m, zc_m : ndarray
        Axial nodes and cell centres [m].
    """

    columns: tuple[str, ...]
    r_m: np.ndarray
    z_m: np.ndarray
    zc_m: np.ndarray


@dataclass
class OutputBlock:
    """L consecutive output levels, in time order (arrays owned by the block).

    Attributes
    ----------
    probes : ndarray (L, n_columns)
        The probe rows (:attr:`OutputLayout.columns`).
    vz_mid_m_s, vr_mid_m_s : ndarray (L, N_r)
        Velocity profiles at z = L/2 [m/s].
    r_mid_m : ndarray (L, N_r)
        Physical radius of the profile nodes [m].
    eta_zt_m : ndarray (L, N_z+1)
        Displacement along the tube [m].
    """

    probes: np.ndarray
    vz_mid_m_s: np.ndarray
    vr_mid_m_s: np.ndarray
    r_mid_m: np.ndarray
    eta_zt_m: np.ndarray

    @property
    def time_s(self) -> np.ndarray:
        return self.probes[:, 0]

    @staticmethod
    def join(blocks: list[OutputBlock], n_columns: int, n_r: int, n_z: int) -> OutputBlock:
        """The blocks as one (empty arrays of the right shapes when there are none)."""
        if not blocks:
            e = np.empty
            return OutputBlock(e((0, n_columns)), e((0, n_r)), e((0, n_r)), e((0, n_r)), e((0, n_z + 1)))
        if len(blocks) == 1:
            return blocks[0]
        names = ("probes", "vz_mid_m_s", "vr_mid_m_s", "r_mid_m", "eta_zt_m")
        return OutputBlock(*(np.concatenate([getattr(b, n) for b in blocks]) for n in names))


class RunOutput(Protocol):
    """What receives a run's outputs (the run calls these in this order)."""

    def begin(self, layout: OutputLayout) -> None:
        """Before the first block."""

    def rows(self, block: OutputBlock) -> None:
        """The next output levels (checked finite)."""

    def field(self, k: int, t_s: float, fields: dict[str, np.ndarray]) -> None:
        """The full fields at step k, t = t_s [s]: ``eta_m``, ``pressure_pa`` (N_z+1,),
        ``vz_m_s`` (N_r, N_z), ``vr_m_s`` (N_r, N_z+1)."""

    def forget_fields(self, before_k: int) -> None:
        """The fields before step ``before_k`` will not be kept (a run that stops at a
        periodic tolerance keeps the last cycle's); an output may free them."""

    def finish(self, kept_fields: list[int]) -> dict[str, Any] | None:
        """After the last block: the steps of the fields kept, in order. Returns the arrays
        of the result (:class:`MemoryOutput`), or None when they went elsewhere."""


class MemoryOutput:
    """Keep every output in memory: the arrays of a :class:`SimulationResult`."""

    def __init__(self) -> None:
        self.blocks: list[OutputBlock] = []
        self.fields: dict[int, tuple[float, dict[str, np.ndarray]]] = {}
        self.layout: OutputLayout | None = None

    def begin(self, layout: OutputLayout) -> None:
        self.layout = layout

    def rows(self, block: OutputBlock) -> None:
        self.blocks.append(block)

    def field(self, k: int, t_s: float, fields: dict[str, np.ndarray]) -> None:
        self.fields[k] = (t_s, fields)

    def forget_fields(self, before_k: int) -> None:
        for old in [j for j in self.fields if j < before_k]:
            del self.fields[old]

    def finish(self, kept_fields: list[int]) -> dict[str, Any]:
        lay = self.layout
        assert lay is not None
        nr, nz = lay.r_m.size, lay.zc_m.size
        b = OutputBlock.join(self.blocks, len(lay.columns), nr, nz)
        self.blocks = []

        def stack(key: str, shape: tuple[int, ...]) -> np.ndarray:
            if not kept_fields:
                return np.empty((0,) + shape)
            return np.stack([self.fields[k][1][key] for k in kept_fields])

        return {
            "time_s": b.probes[:, 0].copy(),
            "probes": {c: b.probes[:, i].copy() for i, c in enumerate(lay.columns)},
            "r_mid_m": b.r_mid_m,
            "vz_mid_m_s": b.vz_mid_m_s,
            "vr_mid_m_s": b.vr_mid_m_s,
            "eta_zt_m": b.eta_zt_m,
            "field_time_s": np.array([self.fields[k][0] for k in kept_fields]),
            "eta_field_m": stack("eta_m", (nz + 1,)),
            "pressure_field_pa": stack("pressure_pa", (nz + 1,)),
            "vz_field_m_s": stack("vz_m_s", (nr, nz)),
            "vr_field_m_s": stack("vr_m_s", (nr, nz + 1)),
        }


class Tail:
    """The last output blocks of a run, covering at least ``span_s`` (all of them when
    ``span_s`` is None is not asked for: then only the last block), and the largest |η| of
    every block seen.

    Parameters
    ----------
    span_s : float or None
        The time the tail must cover [s] (two periods for the cycle-to-cycle change).
    """

    def __init__(self, span_s: float | None) -> None:
        self.span_s = span_s
        self.blocks: list[OutputBlock] = []
        self.eta_max_m = 0.0

    def add(self, block: OutputBlock) -> None:
        if block.eta_zt_m.size:
            self.eta_max_m = max(self.eta_max_m, float(np.max(np.abs(block.eta_zt_m))))
        self.blocks.append(block)
        if self.span_s is None:
            del self.blocks[:-1]
            return
        t_end = float(block.probes[-1, 0])
        # drop the oldest while the rest still covers span_s
        while len(self.blocks) > 1 and t_end - float(self.blocks[1].probes[0, 0]) >= self.span_s * (1 + 1e-9):
            del self.blocks[0]

    def joined(self, n_columns: int, n_r: int, n_z: int) -> OutputBlock:
        """The tail as one block."""
        joined = OutputBlock.join(self.blocks, n_columns, n_r, n_z)
        self.blocks = [joined] if joined.probes.shape[0] else []
        return joined


class DiscardOutput:
    """Keep nothing but what the run itself judges on: the result then holds the last two
    periods (a sweep's metrics of the last cycle need no more)."""

    def begin(self, layout: OutputLayout) -> None:
        pass

    def rows(self, block: OutputBlock) -> None:
        pass

    def field(self, k: int, t_s: float, fields: dict[str, np.ndarray]) -> None:
        pass

    def forget_fields(self, before_k: int) -> None:
        pass

    def finish(self, kept_fields: list[int]) -> None:
        return None
