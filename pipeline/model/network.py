"""A tree of vessels: the problem (:class:`Segment`, :class:`NetworkProblem`), its topology
checks and one global numbering of the unknowns (:class:`Numbering`).

A network has one root, whose inlet carries the inlet condition, junctions where a parent's
outlet meets the inlets of its daughters (:mod:`pipeline.model.junction`), and leaves whose
outlets carry outlet conditions (:mod:`pipeline.model.ends`). Each vessel is today's
:class:`~pipeline.model.parameters.Vessel` with an optional linear taper of its radius and
wall thickness from inlet to outlet. A single vessel is the one-vessel network.

Numbering. Every vessel v of n_v cells has n_v + 1 nodes (η is a nodal unknown of each
vessel: the members of a junction keep their own displacement) and n_v cells (flow and
velocity profile). Vessels are numbered root first, each after its parent; their nodes and
cells are laid end to end in that order. The pressure unknowns are the nodes less the
Dirichlet ends, a junction's members sharing one: the *active* unknowns are numbered
0 … N_a − 1 and the given end pressures follow them, N_a … N_a + N_d − 1.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from .ends import EndCondition, FlowEnd
from .errors import ParameterError
from .junction import JUNCTION_LAWS
from .parameters import Fluid, Vessel
from .problem import EndsTiming

__all__ = ["Segment", "NetworkProblem", "Numbering", "NAME_PATTERN"]

#: what a vessel's name may be
NAME_PATTERN = re.compile(r"[a-z0-9_-]+")


@dataclass(frozen=True)
class Segment:
    """One vessel of a network.

    Parameters
    ----------
    name : str
        Unique, ``[a-z0-9_-]+``.
    vessel : Vessel
        Its parameters at the inlet (``radius_m`` and ``wall_thickness_m`` are the inlet's).
    parent : str or None
        The vessel whose outlet is this one's inlet; None for the root.
    outlet_radius_m, outlet_wall_thickness_m : float or None
        The radius and wall thickness at the outlet [m] of a linear taper (None: as at the
        inlet).
    inlet, outlet : EndCondition or None
        The inlet condition (the root only) and the outlet condition (the leaves only).
    """

    name: str
    vessel: Vessel
    parent: str | None = None
    outlet_radius_m: float | None = None
    outlet_wall_thickness_m: float | None = None
    inlet: EndCondition | None = None
    outlet: EndCondition | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            raise ParameterError("name", self.name, "a vessel name of [a-z0-9_-]+")
        for key in ("outlet_radius_m", "outlet_wall_thickness_m"):
            v = getattr(self, key)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"vessel {self.name!r}: {key}", v, "a length > 0 m")

    @property
    def radius_out_m(self) -> float:
        return self.vessel.radius_m if self.outlet_radius_m is None else float(self.outlet_radius_m)

    @property
    def thickness_out_m(self) -> float:
        h = self.outlet_wall_thickness_m
        return self.vessel.wall_thickness_m if h is None else float(h)

    @property
    def outlet_vessel(self) -> Vessel:
        """The vessel's parameters at its outlet (checked like any vessel's)."""
        return replace(self.vessel, radius_m=self.radius_out_m, wall_thickness_m=self.thickness_out_m)

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Radius R [m], stiffness C0 [Pa/m] and damping D0 [Pa·s/m] of (2.15)/(5.2) at the
        fractions ``s`` ∈ [0, 1] of the length, radius and thickness linear in s."""
        s = np.asarray(s, dtype=float)
        r0, r1 = self.vessel.radius_m, self.radius_out_m
        h0, h1 = self.vessel.wall_thickness_m, self.thickness_out_m
        if r0 == r1 and h0 == h1:
            sh = self.vessel.shell
            return np.full(s.shape, r0), np.full(s.shape, sh.C0), np.full(s.shape, sh.D0)
        R = r0 + (r1 - r0) * s
        h = h0 + (h1 - h0) * s
        shells = [self.vessel.shell_at(float(a), float(b)) for a, b in zip(R, h, strict=True)]
        return R, np.array([c.C0 for c in shells]), np.array([c.D0 for c in shells])


@dataclass(frozen=True)
class NetworkProblem(EndsTiming):
    """A tree of vessels, the fluid and the junction law.

    Parameters
    ----------
    segments : tuple of Segment
        In any order; stored root first, each vessel after its parent.
    fluid : Fluid
    junction : str
        One of :data:`~pipeline.model.junction.JUNCTION_LAWS`.
    """

    segments: tuple[Segment, ...]
    fluid: Fluid
    junction: str = "pressure"
    children: dict[str, tuple[str, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        segs = tuple(self.segments)
        if not segs:
            raise ParameterError("vessel", "none", "at least one [[vessel]]")
        if self.junction not in JUNCTION_LAWS:
            raise ParameterError("network.junction", self.junction, f"one of {list(JUNCTION_LAWS)}")
        names: dict[str, Segment] = {}
        for s in segs:
            if s.name in names:
                raise ParameterError(f"vessel {s.name!r}: name", s.name, "a name no other vessel has")
            names[s.name] = s
        roots = [s.name for s in segs if s.parent is None]
        for s in segs:
            if s.parent is not None and s.parent not in names:
                raise ParameterError(f"vessel {s.name!r}: parent", s.parent, "the name of another vessel")
            if s.parent == s.name:
                raise ParameterError(f"vessel {s.name!r}: parent", s.parent, "another vessel (not itself)")
        if not roots:
            raise ParameterError(
                f"vessel {segs[0].name!r}: parent",
                segs[0].parent,
                "no parent on one vessel (the root; every vessel has one)",
            )
        if len(roots) > 1:
            raise ParameterError(
                f"vessel {roots[1]!r}: parent", "missing", f"a parent (only one root; {roots[0]!r} is one)"
            )
        children: dict[str, list[str]] = {s.name: [] for s in segs}
        for s in segs:
            if s.parent is not None:
                children[s.parent].append(s.name)
        order: list[str] = []
        queue = [roots[0]]
        while queue:
            n = queue.pop(0)
            order.append(n)
            queue.extend(children[n])
        if len(order) < len(segs):
            lost = next(s.name for s in segs if s.name not in order)
            raise ParameterError(
                f"vessel {lost!r}: parent", names[lost].parent, "a parent chain that reaches the root (no cycle)"
            )
        for s in segs:
            leaf = not children[s.name]
            if s.parent is None:
                if s.inlet is None:
                    raise ParameterError(f"vessel {s.name!r}: inlet", "missing", "an inlet condition on the root")
                if "inlet" not in s.inlet.sides or s.inlet.side != "inlet":
                    raise ParameterError(
                        f"vessel {s.name!r}: inlet.condition", s.inlet.name, "a condition allowed at an inlet"
                    )
            elif s.inlet is not None:
                raise ParameterError(f"vessel {s.name!r}: inlet", s.inlet.name, "no inlet (only the root has one)")
            if leaf:
                if s.outlet is None:
                    raise ParameterError(f"vessel {s.name!r}: outlet", "missing", "an outlet condition on every leaf")
                if "outlet" not in s.outlet.sides or s.outlet.side != "outlet":
                    raise ParameterError(
                        f"vessel {s.name!r}: outlet.condition", s.outlet.name, "a condition allowed at an outlet"
                    )
            elif s.outlet is not None:
                raise ParameterError(
                    f"vessel {s.name!r}: outlet",
                    s.outlet.name,
                    "no outlet (the vessel has daughters: only leaves have one)",
                )
            s.outlet_vessel  # noqa: B018  (checks the tapered end like a vessel)
        leaves = [s for s in segs if not children[s.name]]
        root = names[roots[0]]
        if isinstance(root.inlet, FlowEnd) and all(isinstance(s.outlet, FlowEnd) for s in leaves):
            raise ParameterError(
                f"vessel {leaves[0].name!r}: outlet.condition",
                "flow",
                "a pressure, resistance or windkessel at some outlet (flows at every end leave the pressure "
                "undetermined)",
            )
        object.__setattr__(self, "segments", tuple(names[n] for n in order))
        object.__setattr__(self, "children", {k: tuple(v) for k, v in children.items()})

    # -- the tree -------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.segments)

    @property
    def root(self) -> Segment:
        return self.segments[0]

    def leaves(self) -> tuple[Segment, ...]:
        return tuple(s for s in self.segments if not self.children[s.name])

    @property
    def ends(self) -> tuple[EndCondition, ...]:
        """The root's inlet condition, then the leaves' outlet conditions."""
        out = [self.root.inlet] + [s.outlet for s in self.leaves()]
        return tuple(e for e in out if e is not None)


@dataclass
class Numbering:
    """One global numbering of a network's unknowns for given cells per vessel (module
    docstring).

    Attributes
    ----------
    cells : ndarray (V,)
        Cells per vessel.
    node_start, cell_start : ndarray (V + 1,)
        Offsets of each vessel's nodes and cells.
    left, right : ndarray (N_c,)
        The two nodes of every cell (global node indices).
    pid : ndarray (N_n,)
        The pressure index of every node: active 0 … N_a − 1, Dirichlet N_a … N_a + N_d − 1.
    n_active, n_dirichlet : int
    dirichlet : list of (int, int, EndCondition)
        (node, pressure index, condition) of every Dirichlet end.
    flux : list of (int, int, EndCondition)
        (node, pressure index, condition) of every flux end.
    groups : list of ndarray
        The member nodes of every merged or flux-end pressure unknown (junctions and flux
        ends), for observing a level (:func:`~pipeline.model.junction.level_relation`).
    """

    cells: np.ndarray
    node_start: np.ndarray
    cell_start: np.ndarray
    left: np.ndarray
    right: np.ndarray
    pid: np.ndarray
    n_active: int
    n_dirichlet: int
    dirichlet: list
    flux: list
    group_pid: np.ndarray
    groups: list

    @classmethod
    def of(cls, problem: NetworkProblem, cells: dict[str, int]) -> Numbering:
        segs = problem.segments
        n = np.array([cells[s.name] for s in segs], dtype=int)
        for s, k in zip(segs, n, strict=True):
            if k < 2 or k % 2:
                raise ParameterError(f"vessel {s.name!r}: axial_elements", int(k), "an even integer >= 2")
        node_start = np.concatenate([[0], np.cumsum(n + 1)])
        cell_start = np.concatenate([[0], np.cumsum(n)])
        index = {s.name: i for i, s in enumerate(segs)}
        left = np.concatenate([node_start[v] + np.arange(k) for v, k in enumerate(n)])
        right = left + 1
        pid = np.full(node_start[-1], -1, dtype=int)
        dirichlet: list = []
        flux: list = []
        n_act = 0
        members: dict[int, list[int]] = {}
        dir_nodes: list[tuple[int, EndCondition]] = []
        for v, s in enumerate(segs):
            first, last = node_start[v], node_start[v + 1] - 1
            for node in range(first, last + 1):
                end = s.inlet if node == first else s.outlet if node == last else None
                if node == first and s.parent is not None:
                    parent_last = node_start[index[s.parent] + 1] - 1
                    pid[node] = pid[parent_last]
                    members.setdefault(int(pid[node]), [int(parent_last)]).append(int(node))
                    continue
                if end is not None and end.dirichlet:
                    dir_nodes.append((node, end))
                    continue
                pid[node] = n_act
                if end is not None:
                    flux.append((int(node), n_act, end))
                    members[n_act] = [int(node)]
                n_act += 1
        for i, (node, end) in enumerate(dir_nodes):
            pid[node] = n_act + i
            dirichlet.append((int(node), n_act + i, end))
        group_pid = np.array(sorted(members), dtype=int)
        groups = [np.array(members[g], dtype=int) for g in group_pid]
        return cls(
            n, node_start, cell_start, left, right, pid, n_act, len(dir_nodes), dirichlet, flux, group_pid, groups
        )

    @property
    def n_nodes(self) -> int:
        return int(self.node_start[-1])

    @property
    def n_cells(self) -> int:
        return int(self.cell_start[-1])

    def vessel_nodes(self, v: int) -> slice:
        return slice(int(self.node_start[v]), int(self.node_start[v + 1]))

    def vessel_cells(self, v: int) -> slice:
        return slice(int(self.cell_start[v]), int(self.cell_start[v + 1]))
