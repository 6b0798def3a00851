"""openBF's network models (YAML) as network configurations of this pipeline.

``pipeline import-openbf MODEL.yaml --out DIR`` writes ``DIR/<project_name>.toml`` in the
network contract (``[fluid]``, ``[network]``, ``[model]``, ``[numerics]``, ``[[vessel]]`` with
its ``[vessel.inlet]`` / ``[vessel.outlet]``) and ``DIR/inflow.csv``. The format read is
openBF's own (github INSIGNEO/openBF, docs "Configuration"; the source cited below is
``src/vessel.jl`` at commit 03a19a673215c101400608ae4d14830a836d4395):

* **Topology.** Each vessel joins node ``sn`` to node ``tn``; node 1 is the inlet. A vessel's
  parent is the one whose ``tn`` is its ``sn``; a node that two vessels end at (an
  anastomosis) is not a tree and is refused.
* **Tube law.** openBF: P − Pext = β(√A − √A0)/A0, β = (4/3)√π E h0 (Poisson ratio 0.5 fixed
  in its source: β = √(π/A0) h0 E/(1 − σ²) per node). With A = πr² that is
  P − Pext = (4/3) E h0 (r − R0)/R0², linear in the radius: exactly this model's wall law
  with ``prestress_term = false`` and ``pressure_law = "linear"`` (C0 = E h/(R²(1 − σ²)) times
  the shell's bending factor 1 + h²/12R²: 1.001–1.009 on ADAN56, whose walls are thick), referenced at
  ``reference_pressure_pa`` = Pext, with R = R0 (or a linear taper Rp → Rd) and h = h0.
* **Omitted h0.** openBF's source computes it from the local radius (R0 in m):
  h0 = R0 (a e^{b R0} + c e^{d R0}), a = 0.2802, b = −505.3 m⁻¹, c = 0.1324, d = −11.14 m⁻¹
  (:func:`openbf_wall_thickness_m`). A tapered vessel gets the formula at both ends and a
  linear taper between them (the contract's ``inlet_wall_thickness_m`` /
  ``outlet_wall_thickness_m``).
* **Outlets.** R1, R2, Cc: the three-element Windkessel (R1 proximal). R1 and Cc without R2:
  openBF's docs call it a two-element Windkessel, but its source sets R2 = R1 − ρc0/A0 at the
  outlet and keeps R1 proximal, so it is imported as that three-element Windkessel (said
  once). R1 alone: a resistance. ``inlet_impedance_matching``: R1 = ρc0/A0 (the linearised
  characteristic impedance at the outlet's A0), R2 = R1 + R2 − ρc0/A0. A reflection
  coefficient −1 < Rt < 1 (``outlet: reflection`` or ``Rt``): the resistance with the same
  linear reflection, R = (ρc0/A0)(1 + Rt)/(1 − Rt), to Pext. The Windkessel's outflow
  pressure ``Pout`` (default 0, absolute) is ``venous_pressure_pa`` = Pout − Pext.
  c0 = √(2 E h0/(3 ρ R0)) at the outlet.
* **Output density.** ``solver.jump``, the number of time points openBF writes per cardiac
  cycle (default 100; openBF's docs/src/man/config.md, github INSIGNEO/openBF), is the run's
  output interval: ``[numerics] output_interval_s`` = period / jump (the probes, profiles and
  everything computed from them at the times the model's own tool would write).
* **Ignored, said once.** ``gamma_profile`` (openBF's assumed velocity profile: the profile is
  resolved here), ``M`` (the resolution defaults per vessel from its physics), the other
  ``solver`` keys (``Ccfl``, ``cycles``, ``convergence_tolerance``: the run starts on its
  periodic state), ``write_results``, ``to_save``, ``initial_pressure``, ``initial_flow``.
* **Refused, one line naming the file and key** (exit 2, nothing written): malformed YAML, a
  missing key, an unknown key or outlet type, a non-number, ``visco-elastic: true`` (openBF's
  viscoelastic law is not this model's), Pext differing between vessels, |Rt| ≥ 1, a leaf with
  no outlet, an outlet on an inner vessel, an inflow table that is not one period.

The inflow (openBF: a two-column file, time [s] and Q [m³/s], one cardiac cycle from t = 0;
``inlet_file`` or ``<project_name>_inlet.dat`` beside the YAML) becomes ``inflow.csv``
(``time_s, flow_m3_s``, every number as read), a periodic flow table at the root's inlet.
The run is set to two cycles from the periodic state (``start = "periodic"``), the zeroth
order (``corrections = []``): its default is then the semi-discrete periodic solution
(``periodic_solution``, :mod:`pipeline.model.network_orbit`), no time steps.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import MISSING, ConfigError, read_user_text

__all__ = [
    "ImportedNetwork",
    "import_openbf",
    "write_imported",
    "openbf_wall_thickness_m",
    "openbf_beta",
    "characteristic_impedance_pa_s_m3",
]

#: where the formulas below are read (the repository's source, not its docs)
OPENBF_SOURCE = "openBF src/vessel.jl (github INSIGNEO/openBF, commit 03a19a673215c101400608ae4d14830a836d4395)"
#: the constants of openBF's wall-thickness formula h0 = R0 (a e^{b R0} + c e^{d R0}) [-, 1/m, -, 1/m]
H0_A, H0_B, H0_C, H0_D = 0.2802, -505.3, 0.1324, -11.14
#: openBF's Poisson ratio (fixed in its source: sigma = 0.5)
POISSON = 0.5

_TOP = {"project_name", "inlet_file", "write_results", "output_directory", "blood", "solver", "network"}
_SOLVER = {"Ccfl", "cycles", "jump", "convergence_tolerance"}
#: openBF's default ``solver.jump``: time points written per cardiac cycle
OPENBF_JUMP = 100
_IGNORED_VESSEL = {"M", "to_save", "initial_pressure", "initial_flow", "gamma_profile", "gamma profile"}
_VESSEL = {
    "label", "sn", "tn", "L", "E", "R0", "Rp", "Rd", "h0", "Pext", "visco-elastic",
    "outlet", "Rt", "R1", "R2", "Cc", "Pout", "inlet_impedance_matching",
} | _IGNORED_VESSEL  # fmt: skip
_OUTLET_KEYS = ("outlet", "Rt", "R1", "R2", "Cc", "Pout", "inlet_impedance_matching")
_OUTLET_TYPES = ("wk3", "wk2", "reflection")
_NAME = re.compile(r"[^a-z0-9_-]+")


def openbf_wall_thickness_m(radius_m: float) -> float:
    """openBF's wall thickness for a lumen radius when ``h0`` is omitted [m].

    h0 = R0 (a e^{b R0} + c e^{d R0}) with a = 0.2802, b = −505.3 m⁻¹, c = 0.1324,
    d = −11.14 m⁻¹ (R0 in m), as ``Vessel`` in openBF's src/vessel.jl computes it per node.
    """
    r = float(radius_m)
    return r * (H0_A * math.exp(H0_B * r) + H0_C * math.exp(H0_D * r))


def openbf_beta(young_modulus_pa: float, wall_thickness_m: float) -> float:
    """β = (4/3)√π E h0 of openBF's tube law P − Pext = β(√A − √A0)/A0 [Pa·m]."""
    return 4.0 / 3.0 * math.sqrt(math.pi) * young_modulus_pa * wall_thickness_m


def characteristic_impedance_pa_s_m3(density: float, young_modulus_pa: float, h_m: float, radius_m: float) -> float:
    """ρ c0 / A0 with c0 = √(2 E h0 / (3 ρ R0)), openBF's wave speed at A0 [Pa·s/m³]."""
    c0 = math.sqrt(2.0 * young_modulus_pa * h_m / (3.0 * density * radius_m))
    return density * c0 / (math.pi * radius_m**2)


@dataclass
class ImportedNetwork:
    """An openBF model read into the network contract.

    Attributes
    ----------
    name : str
        The model's ``project_name`` (the file stem without one).
    sections : dict
        ``fluid``, ``network``, ``model``, ``numerics``: flat tables of the configuration.
    vessels : list of dict
        One table per vessel in the file's order, with ``inlet`` / ``outlet`` sub-tables.
    labels : dict of str -> str
        openBF label of every vessel by its name here.
    inflow : list of (str, str)
        The inflow table's rows (time [s], flow [m³/s]) as written in openBF's file.
    period_s : float
        The inflow's period, its last time [s].
    notes : list of str
        What the import did not carry over or changed in form, each said once.
    """

    name: str
    sections: dict[str, dict[str, Any]]
    vessels: list[dict[str, Any]]
    labels: dict[str, str]
    inflow: list[tuple[str, str]]
    period_s: float
    notes: list[str] = field(default_factory=list)

    def toml(self, source: str = "") -> str:
        """The configuration as TOML text (``source``: the YAML named in its header)."""
        out = [
            f"# {self.name}: imported from openBF's {source or 'model'} by `pipeline import-openbf` (docs/openbf.md).",
            "# Tube law: openBF's P - Pext = beta (sqrt(A) - sqrt(A0))/A0, beta = (4/3) sqrt(pi) E h0, is",
            "# P - Pext = (4/3) E h0 (r - R0)/R0^2: this model's linear wall law without prestress, referenced",
            "# at reference_pressure_pa = Pext; every pressure below is relative to it.",
        ]
        out += [f"# note: {n}" for n in self.notes]
        for sec, table in self.sections.items():
            out.append(f"\n[{sec}]")
            out += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        for v in self.vessels:
            label = self.labels[v["name"]]
            out.append("\n[[vessel]]" + (f"  # openBF label {label}" if label != v["name"] else ""))
            out += [f"{k} = {_toml_value(x)}" for k, x in v.items() if not isinstance(x, dict)]
            for sub in ("inlet", "outlet"):
                if sub in v:
                    out.append(f"[vessel.{sub}]")
                    out += [f"{k} = {_toml_value(x)}" for k, x in v[sub].items()]
        return "\n".join(out) + "\n"

    def inflow_csv(self) -> str:
        """``inflow.csv``: ``time_s, flow_m3_s``, the numbers as openBF's file writes them."""
        return "time_s,flow_m3_s\n" + "".join(f"{t},{q}\n" for t, q in self.inflow)


def _toml_value(v: Any) -> str:
    from .config import _toml_value as value

    return value(v)


def _number(file: Path, where: str, value: Any, positive: bool = True) -> float:
    """A YAML number (PyYAML reads ``1e-13``, without a dot, as a string: YAML 1.1)."""
    if isinstance(value, bool) or value is None:
        raise ConfigError(file, where, MISSING if value is None else value, "a number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(file, where, value, "a number") from None
    if not math.isfinite(x) or (positive and x <= 0):
        raise ConfigError(file, where, value, "a finite number > 0" if positive else "a finite number")
    return x


def _node(file: Path, where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(file, where, value, "a node number (an integer)")
    return value


def _read_yaml(path: Path) -> dict:
    import yaml

    text = read_user_text(path, "an openBF model (YAML)")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "syntax"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(path, where, problem, "valid YAML") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "document", type(data).__name__, "a YAML mapping with blood and network")
    return data


def _read_inflow(path: Path, label: Path) -> tuple[list[tuple[str, str]], float]:
    """openBF's inlet file: whitespace-separated time [s] and flow [m³/s], one period from 0."""
    text = read_user_text(path, "openBF's inlet file (time [s] and flow [m^3/s] per line)", label)
    rows: list[tuple[str, str]] = []
    values: list[tuple[float, float]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 2:
            raise ConfigError(path, f"line {n}", line.strip(), "two numbers: time [s] and flow [m^3/s]")
        t = _number(path, f"line {n} time", parts[0], positive=False)
        q = _number(path, f"line {n} flow", parts[1], positive=False)
        if values and t <= values[-1][0]:
            raise ConfigError(path, f"line {n} time", parts[0], f"a time after {values[-1][0]} s (times increase)")
        rows.append((parts[0], parts[1]))
        values.append((t, q))
    if len(values) < 2:
        raise ConfigError(path, "rows", len(values), "at least two rows")
    if values[0][0] != 0.0:
        raise ConfigError(path, "line 1 time", rows[0][0], "0 (openBF's cycle starts at t = 0)")
    (t0, q0), (t1, q1) = values[0], values[-1]
    if abs(q1 - q0) > 1e-9 * max(abs(q) for _, q in values):
        raise ConfigError(
            path, "last row flow", rows[-1][1], f"the first row's flow {rows[0][1]} again (one period, ends included)"
        )
    return rows, t1 - t0


def _name(label: str) -> str:
    return _NAME.sub("_", label.lower()).strip("_") or "vessel"


def import_openbf(path: str | Path, inflow: str | Path | None = None) -> ImportedNetwork:
    """Read an openBF model into the network contract, or raise :class:`ConfigError` naming the
    file and key. Nothing is written.

    Parameters
    ----------
    path : path
        The model (YAML).
    inflow : path, optional
        openBF's inlet file, if not the model's ``inlet_file`` (or ``<project_name>_inlet.dat``)
        beside it.
    """
    file = Path(path)
    data = _read_yaml(file)
    for k in data:
        if k not in _TOP:
            raise ConfigError(file, str(k), data[k], f"one of openBF's keys {sorted(_TOP)}")
    notes: list[str] = []
    name = _name(str(data.get("project_name") or file.stem))
    blood = data.get("blood", MISSING)
    if not isinstance(blood, dict):
        raise ConfigError(file, "blood", blood, "a mapping with rho [kg/m^3] and mu [Pa s]")
    for k in blood:
        if k not in ("rho", "mu"):
            raise ConfigError(file, f"blood.{k}", blood[k], "rho or mu")
    rho = _number(file, "blood.rho", blood.get("rho"))
    mu = _number(file, "blood.mu", blood.get("mu"))
    solver = data.get("solver", {})
    if not isinstance(solver, dict):
        raise ConfigError(file, "solver", solver, "a mapping")
    for k in solver:
        if k not in _SOLVER:
            raise ConfigError(file, f"solver.{k}", solver[k], f"one of openBF's solver keys {sorted(_SOLVER)}")
    jump = solver.get("jump", OPENBF_JUMP)
    if isinstance(jump, bool) or not isinstance(jump, int) or jump < 1:
        raise ConfigError(file, "solver.jump", jump, "a whole number of time points per cycle >= 1")
    if set(solver) - {"jump"} or "write_results" in data:
        notes.append(
            "openBF's solver keys Ccfl, cycles and convergence_tolerance and write_results are not carried over: "
            "the run starts on its periodic state and writes every vessel's probes"
        )
    network = data.get("network", MISSING)
    if not isinstance(network, list) or not network:
        raise ConfigError(file, "network", network, "a list of vessels")

    raw = []
    for i, v in enumerate(network):
        where = f"network[{i}]"
        if not isinstance(v, dict):
            raise ConfigError(file, where, v, "a mapping of a vessel's keys")
        label = v.get("label", MISSING)
        if not isinstance(label, str) or not label:
            raise ConfigError(file, f"{where}.label", label, "a vessel's label")
        where = f"network[{i}] ({label})"
        for k in v:
            if k not in _VESSEL:
                raise ConfigError(file, f"{where}.{k}", v[k], "one of openBF's vessel keys")
        if v.get("visco-elastic", False) is not False:
            raise ConfigError(
                file,
                f"{where}.visco-elastic",
                v["visco-elastic"],
                "false (openBF's viscoelastic wall law is not this model's)",
            )
        raw.append(
            (
                where,
                label,
                v,
                _node(file, f"{where}.sn", v.get("sn", MISSING)),
                _node(file, f"{where}.tn", v.get("tn", MISSING)),
            )
        )

    names: dict[str, str] = {}
    ends_at: dict[int, int] = {}
    for i, (where, label, _v, sn, tn) in enumerate(raw):
        n = _name(label)
        if n in names:
            raise ConfigError(file, f"{where}.label", label, f"a label unique in lower case (also {names[n]!r})")
        names[n] = label
        if sn == tn:
            raise ConfigError(file, f"{where}.tn", tn, f"a node other than its sn {sn}")
        if tn in ends_at:
            other = raw[ends_at[tn]][1]
            raise ConfigError(
                file, f"{where}.tn", tn, f"a node no other vessel ends at ({other!r} does: a tree, not an anastomosis)"
            )
        ends_at[tn] = i
    roots = [i for i, r in enumerate(raw) if r[3] == 1]
    if len(roots) != 1:
        raise ConfigError(
            file, "network sn", [raw[i][1] for i in roots] or MISSING, "exactly one vessel from node 1 (the inlet)"
        )
    starts = {r[3] for r in raw}
    pexts = []
    vessels: list[dict[str, Any]] = []
    h_formula: list[str] = []
    wk2: list[str] = []
    reflection: list[str] = []
    matched: list[str] = []
    ignored: set[str] = set()
    for i, (where, label, v, sn, tn) in enumerate(raw):
        if sn != 1 and sn not in ends_at:
            raise ConfigError(file, f"{where}.sn", sn, "node 1 or a node another vessel ends at (its parent)")
        pexts.append((where, _number(file, f"{where}.Pext", v.get("Pext", 0.0), positive=False)))
        ignored |= {k for k in v if k in _IGNORED_VESSEL}
        E = _number(file, f"{where}.E", v.get("E", MISSING))
        out: dict[str, Any] = {"name": _name(label)}
        if sn != 1:
            out["parent"] = _name(raw[ends_at[sn]][1])
        if "R0" in v:
            if "Rp" in v or "Rd" in v:
                raise ConfigError(file, f"{where}.Rp", v.get("Rp", v.get("Rd")), "R0 or Rp/Rd, not both")
            rp = rd = _number(file, f"{where}.R0", v["R0"])
        elif "Rp" in v:
            rp = _number(file, f"{where}.Rp", v["Rp"])
            rd = _number(file, f"{where}.Rd", v["Rd"]) if "Rd" in v else rp
        else:
            raise ConfigError(file, f"{where}.R0", MISSING, "the lumen radius R0 [m] (or Rp and Rd)")
        if "h0" in v:
            hp = hd = _number(file, f"{where}.h0", v["h0"])
        else:
            hp, hd = openbf_wall_thickness_m(rp), openbf_wall_thickness_m(rd)
            h_formula.append(label)
        if rp == rd:
            out["radius_m"] = rp
        else:
            out["inlet_radius_m"], out["outlet_radius_m"] = rp, rd
        out["length_m"] = _number(file, f"{where}.L", v.get("L", MISSING))
        if hp == hd:
            out["wall_thickness_m"] = hp
        else:
            out["inlet_wall_thickness_m"], out["outlet_wall_thickness_m"] = hp, hd
        out["young_modulus_pa"] = E
        out["poisson_ratio"] = POISSON
        out["wall_viscosity_pa_s"] = 0.0
        if i == roots[0]:
            out["inlet"] = {"condition": "flow", "kind": "table", "file": "inflow.csv", "periodic": True}
        has_outlet = [k for k in _OUTLET_KEYS if k in v]
        is_leaf = tn not in starts
        if has_outlet and not is_leaf:
            k = has_outlet[0]
            raise ConfigError(file, f"{where}.{k}", v[k], f"no outlet on a vessel that node {tn} continues")
        if is_leaf:
            z0 = characteristic_impedance_pa_s_m3(rho, E, hd, rd)
            out["outlet"] = _outlet(file, where, v, z0, pexts[-1][1], (wk2, reflection, matched), label)
        vessels.append(out)

    p_ext = pexts[0][1]
    for where, p in pexts:
        if p != p_ext:
            raise ConfigError(file, f"{where}.Pext", p, f"one Pext for the whole network ({pexts[0][0]} has {p_ext})")
    # the venous pressure relative to the reference pressure
    for v in vessels:
        o = v.get("outlet", {})
        if "venous_pressure_pa" in o:
            o["venous_pressure_pa"] = o["venous_pressure_pa"] - p_ext

    inlet_rel = str(data.get("inlet_file") or f"{data.get('project_name') or file.stem}_inlet.dat")
    inlet = Path(inflow) if inflow is not None else file.parent / inlet_rel
    if not inlet.is_file():
        raise ConfigError(
            file, "inlet_file", str(inflow or inlet_rel), "openBF's inlet file beside the model (or --inflow FILE)"
        )
    rows, period = _read_inflow(inlet, file)
    if ignored & {"gamma_profile", "gamma profile"}:
        spelt = " (written 'gamma profile', which openBF itself does not read)" if "gamma profile" in ignored else ""
        notes.append(
            f"gamma_profile{spelt}, openBF's assumed velocity profile, has no meaning here: "
            "the radial profile is resolved"
        )
    rest = sorted(ignored - {"gamma_profile", "gamma profile"})
    if rest:
        notes.append(f"{', '.join(rest)} not carried over (the resolution defaults per vessel from its physics)")
    if h_formula:
        notes.append(
            f"h0 omitted in {len(h_formula)} vessel(s): openBF's formula h0 = R0 (0.2802 e^(-505.3 R0) + 0.1324 "
            f"e^(-11.14 R0)) ({OPENBF_SOURCE}), at both ends of a tapered vessel, linear between"
        )
    if wk2:
        notes.append(
            f"R1 and Cc without R2 ({len(wk2)} outlet(s)): openBF's source sets R2 = R1 - rho c0/A0 and keeps R1 "
            "proximal (a three-element Windkessel, though its docs say two-element); imported as that"
        )
    if matched:
        notes.append(
            f"inlet_impedance_matching ({len(matched)} outlet(s)): R1 = rho c0/A0 at the outlet's A0, R2 = R1 + R2 - R1"
        )
    if reflection:
        notes.append(
            f"reflection coefficient Rt ({len(reflection)} outlet(s)): the resistance with the same linear reflection, "
            "R = (rho c0/A0)(1 + Rt)/(1 - Rt), to Pext"
        )
    sections: dict[str, dict[str, Any]] = {
        "fluid": {"density_kg_m3": rho, "viscosity_pa_s": mu},
        "network": {"reference_pressure_pa": p_ext},
        "model": {"corrections": [], "prestress_term": False, "pressure_law": "linear"},
        # openBF's jump points a cycle, as openBF would write them
        "numerics": {"start": "periodic", "duration_s": 2.0 * period, "output_interval_s": period / jump},
    }
    labels = {v["name"]: r[1] for v, r in zip(vessels, raw, strict=True)}
    return ImportedNetwork(name, sections, vessels, labels, rows, period, notes)


def _outlet(
    file: Path, where: str, v: dict, z0: float, p_ext: float, counts: tuple[list, list, list], label: str
) -> dict:
    """The outlet condition of a leaf (``venous_pressure_pa`` still absolute here)."""
    wk2, reflection, matched = counts
    kind = v.get("outlet")
    if kind is not None and kind not in _OUTLET_TYPES:
        raise ConfigError(file, f"{where}.outlet", kind, f"one of openBF's outlet types {list(_OUTLET_TYPES)}")
    pout = _number(file, f"{where}.Pout", v.get("Pout", 0.0), positive=False)
    if kind == "reflection" or ("Rt" in v and "R1" not in v):
        rt = _number(file, f"{where}.Rt", v.get("Rt", 0.0), positive=False)
        if not -1.0 < rt < 1.0:
            raise ConfigError(file, f"{where}.Rt", v["Rt"], "a reflection coefficient -1 < Rt < 1 (a resistance here)")
        reflection.append(label)
        return {"condition": "resistance", "resistance_pa_s_m3": z0 * (1 + rt) / (1 - rt), "venous_pressure_pa": p_ext}
    if "R1" not in v:
        raise ConfigError(file, f"{where}.R1", MISSING, "an outlet on a leaf: R1, R2 and Cc (or R1 and Cc, or Rt)")
    r1 = _number(file, f"{where}.R1", v["R1"])
    if "Cc" not in v:
        if "R2" in v:
            raise ConfigError(file, f"{where}.Cc", MISSING, "the compliance Cc [m^3/Pa] of the Windkessel")
        return {"condition": "resistance", "resistance_pa_s_m3": r1, "venous_pressure_pa": pout}
    cc = _number(file, f"{where}.Cc", v["Cc"])
    if "R2" in v:
        r2 = _number(file, f"{where}.R2", v["R2"])
    else:
        wk2.append(label)
        r2 = r1 - z0
        if r2 <= 0:
            raise ConfigError(
                file, f"{where}.R1", v["R1"], f"R1 > rho c0/A0 = {z0:.6g} Pa s/m^3 (openBF's R2 = R1 - rho c0/A0)"
            )
    if v.get("inlet_impedance_matching", False) is True:
        matched.append(label)
        r1, r2 = z0, r1 + r2 - z0
        if r2 <= 0:
            raise ConfigError(file, f"{where}.R2", v.get("R2"), f"R1 + R2 > rho c0/A0 = {z0:.6g} Pa s/m^3")
    elif v.get("inlet_impedance_matching", False) is not False:
        raise ConfigError(file, f"{where}.inlet_impedance_matching", v["inlet_impedance_matching"], "true or false")
    return {
        "condition": "windkessel",
        "proximal_resistance_pa_s_m3": r1,
        "compliance_m3_pa": cc,
        "distal_resistance_pa_s_m3": r2,
        "venous_pressure_pa": pout,
    }


def write_imported(imported: ImportedNetwork, out: str | Path, source: str = "") -> Path:
    """Write ``<name>.toml`` and ``inflow.csv`` into ``out`` (all or nothing; an existing
    ``out`` is replaced only if the pipeline wrote it). Returns the configuration's path."""
    from .atomic import atomic_directory

    folder = Path(out)
    with atomic_directory(folder) as tmp:
        (tmp / f"{imported.name}.toml").write_text(imported.toml(source), encoding="utf-8")
        (tmp / "inflow.csv").write_text(imported.inflow_csv(), encoding="utf-8")
    return folder / f"{imported.name}.toml"
