"""The MCAP recording (``recording.mcap``) of a run, for Foxglove and other MCAP tools.

* One channel per quantity, ``/simulated/<label>/<probe>``, ``/measured/<name>`` (measured,
  reported, digitised or reconstructed data) and ``/reference/<name>`` (results of another
  model, e.g. a benchmark's 3D solution, placed beside the simulation it was compared with), with JSON
  messages ``{"timestamp": {"sec", "nsec"}, "value": ...}`` under registered JSON schemas, so
  Foxglove's Plot panel plots every numeric field.
* ``/simulated/<label>/profile_mid``: per output time, the arrays ``r_m``, ``vz_m_s``,
  ``vr_m_s``; ``/simulated/<label>/loop_pressure_diameter``: the last cycle's loop as arrays.
* ``/measured/judged/<metric>`` or ``/reference/judged/<metric>`` and
  ``/simulated/judged/<metric>``: every judged number with a reference that no probe channel
  shows (a modulus, a lag, a calibrated E), each in its own unit, over the judged cycle.
* Metrics (plain text: value, unit, reference, threshold, result), provenance, the regime and
  the warnings of each simulation as metadata records; zstd chunks; messages in log-time order.
* Timestamps are the *simulated* time from t = 0 (log time = publish time = simulated time), so
  a tool that reads them as wall-clock time shows 1970-01-01T00:00:00 at the start of a run.
"""

from __future__ import annotations

import json

import numpy as np
import orjson

from ..units import unit_of_column
from .content import PROBES_RECORDED, RunContent
from .mcap_columns import ColumnarMcapWriter
from .network_view import networks_of, write_networks_mcap

__all__ = ["write_mcap", "SCHEMAS"]


def _regime_text(v) -> str:
    """A regime entry as plain text: numbers to 6 digits, lines joined, the corrections'
    sizes as JSON."""
    if v is None:
        return ""
    if isinstance(v, bool):  # a flag (grid_oscillation_flag)
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return f"{v:.6g}"
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return "; ".join(v)


def _text(v) -> str:
    """A metadata value as plain text: numbers in full precision, lists and tables as JSON."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, str)):
        return str(v)
    return json.dumps(v, sort_keys=True)


_TIME = {
    "type": "object",
    "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
}


def _scalar_schema(title: str, unit: str) -> dict:
    return {
        "type": "object",
        "title": title,
        "properties": {"timestamp": _TIME, "value": {"type": "number", "description": f"[{unit}]"}},
    }


#: the array schemas (scalar schemas are built per quantity by _scalar_schema)
SCHEMAS: dict[str, dict] = {
    "pipeline.Profile": {
        "type": "object",
        "title": "pipeline.Profile",
        "properties": {
            "timestamp": _TIME,
            "r_m": {"type": "array", "items": {"type": "number"}, "description": "[m]"},
            "vz_m_s": {"type": "array", "items": {"type": "number"}, "description": "[m/s]"},
            "vr_m_s": {"type": "array", "items": {"type": "number"}, "description": "[m/s]"},
        },
    },
    "pipeline.Loop": {
        "type": "object",
        "title": "pipeline.Loop",
        "properties": {
            "timestamp": _TIME,
            "diameter_m": {"type": "array", "items": {"type": "number"}, "description": "[m]"},
            "pressure_pa": {"type": "array", "items": {"type": "number"}, "description": "[Pa]"},
        },
    },
}


def _ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def _items(a) -> list[bytes]:
    """The JSON text of each element of a 1-D array of numbers (one encoding, split)."""
    a = np.asarray(a)
    if not a.size:
        return []
    return orjson.dumps(np.ascontiguousarray(a), option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",")


def _stamps(ns: np.ndarray) -> list[bytes]:
    """The JSON timestamps ``{"sec": s, "nsec": n}`` of times [ns]."""
    sec, nsec = np.divmod(np.asarray(ns, dtype=np.int64), 1_000_000_000)
    return list(map(b'{"sec":%s,"nsec":%s}'.__mod__, zip(_items(sec), _items(nsec), strict=True)))


def _floats(a) -> bytes:
    # orjson writes the shortest round-trip form of each double, like repr, but in C
    return orjson.dumps(np.ascontiguousarray(a, dtype=float), option=orjson.OPT_SERIALIZE_NUMPY)


def _rows(a) -> list[bytes]:
    """The JSON array of each row of a 2-D array of doubles (one encoding, split)."""
    a = np.ascontiguousarray(a, dtype=float)
    if not a.shape[0]:
        return []
    if not a.shape[1]:
        return [b"[]"] * a.shape[0]
    return [b"[%s]" % row for row in _floats(a)[2:-2].split(b"],[")]


def _scalar_payloads(stamps: list[bytes], values) -> list[bytes]:
    """``{"timestamp": {...}, "value": v}`` for every (timestamp, value) pair."""
    if not stamps:
        return []
    vals = _items(np.asarray(values, dtype=float))
    return list(map(b'{"timestamp":%s,"value":%s}'.__mod__, zip(stamps, vals, strict=True)))


def write_mcap(
    content: RunContent, path, provenance_extra: dict | None = None, networks: dict | None = None
) -> dict[str, int]:
    """Write ``path``; return the number of messages per topic. ``networks`` are the run's
    network simulations (:func:`.network_view.networks_of`, read here when not given)."""
    w = ColumnarMcapWriter(library="arterial-fsi-pipeline")
    schema_ids: dict[str, int] = {}

    def schema(name: str, body: dict) -> int:
        key = name + json.dumps(body, sort_keys=True)
        if key not in schema_ids:
            schema_ids[key] = w.register_schema(name, "jsonschema", json.dumps(body, sort_keys=True).encode())
        return schema_ids[key]

    for label, sim in sorted(content.simulations.items()):
        ns = _ns(sim.time_s)
        stamps = _stamps(ns)  # shared by every channel of this simulation
        for col, _ in PROBES_RECORDED:
            unit = unit_of_column(col)
            cid = w.register_channel(
                f"/simulated/{label}/{col}",
                "json",
                schema(f"pipeline.Scalar.{col}", _scalar_schema(col, unit)),
                {"kind": "simulated"},
            )
            w.add_messages(cid, ns, _scalar_payloads(stamps, sim.probes[col]))
        cid = w.register_channel(
            f"/simulated/{label}/profile_mid",
            "json",
            schema("pipeline.Profile", SCHEMAS["pipeline.Profile"]),
            {"kind": "simulated"},
        )
        rs = _rows(sim.r_mid_m)  # the physical radius (it moves in the free-boundary formulation)
        vz, vr = _rows(sim.vz_mid_m_s), _rows(sim.vr_mid_m_s)
        profile = b'{"timestamp":%s,"r_m":%s,"vz_m_s":%s,"vr_m_s":%s}'
        w.add_messages(cid, ns, list(map(profile.__mod__, zip(stamps, rs, vz, vr, strict=True))))
        cid = w.register_channel(
            f"/simulated/{label}/loop_pressure_diameter",
            "json",
            schema("pipeline.Loop", SCHEMAS["pipeline.Loop"]),
            {"kind": "simulated", "cycle": "last"},
        )
        sel = sim.last_cycle()
        body = b'{"timestamp":%s,"diameter_m":%s,"pressure_pa":%s}' % (
            stamps[-1],
            _floats(sim.probes["diameter_mid_m"][sel]),
            _floats(sim.probes["pressure_mid_pa"][sel]),
        )
        w.add_messages(cid, ns[-1:], [body])
    for ref in content.references:
        sim = content.simulations[ref.simulation]
        meta = {"kind": ref.kind, "source": ref.source, "unit": ref.unit}
        cid = w.register_channel(
            f"/measured/{ref.name}",
            "json",
            schema(f"pipeline.Scalar.{ref.column}", _scalar_schema(ref.column, ref.unit)),
            meta,
        )
        t = _ns(sim.time_s[sim.last_cycle()][[0, -1]])
        w.add_messages(cid, t, _scalar_payloads(_stamps(t), [ref.value, ref.value]))
    first = content.simulations[sorted(content.simulations)[0]]
    t_judged = _ns(first.time_s[first.last_cycle()][[0, -1]])
    for row in content.judged_rows():
        # a judged number and its reference (a modulus, a lag, a calibrated E), in its own unit
        group = "reference" if row["kind"] in ("exact", "simulated") else "measured"
        for topic, value, kind in (
            (f"/{group}/judged/{row['id']}", row["reference"], row["kind"]),
            (f"/simulated/judged/{row['id']}", row["value"], "simulated"),
        ):
            cid = w.register_channel(
                topic,
                "json",
                schema(f"pipeline.Judged.{row['id']}", _scalar_schema(row["id"], row["unit"])),
                {"kind": kind, "source": row["source"] if kind != "simulated" else "this model", "unit": row["unit"]},
            )
            w.add_messages(cid, t_judged, _scalar_payloads(_stamps(t_judged), [value, value]))
    for ms in content.measured:
        sim = content.simulations.get(ms.simulation or "", next(iter(content.simulations.values())))
        meta = {"kind": ms.kind, "source": ms.source, "unit": unit_of_column(ms.column)}
        if ms.model:
            meta["model"] = ms.model
        if ms.simulation:
            meta["placed_beside"] = ms.simulation
        cid = w.register_channel(
            f"/{ms.group}/{ms.name}",
            "json",
            schema(f"pipeline.Scalar.{ms.column}", _scalar_schema(ms.column, unit_of_column(ms.column))),
            meta,
        )
        t = _ns(sim.in_last_cycle(ms.time_s))
        w.add_messages(cid, t, _scalar_payloads(_stamps(t), ms.values))

    # the timestamps of each time array given (by identity): a network's vessels share one
    stamped: dict[int, tuple[np.ndarray, np.ndarray, list[bytes]]] = {}

    def scalar_channel(topic: str, col: str, t, values, meta: dict) -> None:
        unit = unit_of_column(col)
        cid = w.register_channel(topic, "json", schema(f"pipeline.Scalar.{col}", _scalar_schema(col, unit)), meta)
        held = stamped.get(id(t))
        if held is None or held[0] is not t:
            ns = _ns(t)
            held = stamped[id(t)] = (t, ns, _stamps(ns))  # holding t, so that its id is not reused
        w.add_messages(cid, held[1], _scalar_payloads(held[2], values))

    nets = networks_of(content) if networks is None else networks
    write_networks_mcap(nets, scalar_channel, w.add_metadata)
    doc = content.metrics
    for m in doc["metrics"]:
        ref = m["reference"]
        w.add_metadata(
            f"metric/{m['id']}",
            {
                "role": m["role"],
                "value": _text(m["value"]),
                "unit": m["unit"],
                "reference": "" if not ref else f"{_text(ref['value'])} {ref['unit']} ({ref['kind']}: {ref['source']})",
                "compare": m["compare"],
                "score": _text(m["score"]),
                "threshold": ""
                if m["threshold"] is None
                else f"{_text(m['threshold'])} {m['threshold_unit'] or ''}".strip(),
                "result": {True: "pass", False: "FAIL", None: "not judged"}[m["passed"]]
                + (" (known gap)" if m["passed"] is False and m.get("known_gap") else ""),
            },
        )
    for label, reg in sorted((doc.get("regime") or {}).items()):
        # the expansion's regime of each simulation and the warnings of the run, as plain text
        w.add_metadata(
            f"regime/{label}",
            {k: _regime_text(v) for k, v in sorted(reg.items())},
        )
    for label, ws in sorted((doc.get("warnings") or {}).items()):
        w.add_metadata(f"warnings/{label}", {str(i): text for i, text in enumerate(ws)})
    prov = dict(doc["provenance"])
    if provenance_extra:
        prov.update(provenance_extra)
    w.add_metadata("provenance", {k: _text(v) for k, v in sorted(prov.items())})
    w.add_metadata(
        "experiment",
        {
            "name": doc["experiment"],
            "title": doc["title"],
            "question": doc["question"],
            "paper": doc["paper"],
            "datasets": json.dumps(doc["datasets"], sort_keys=True),
        },
    )
    with open(path, "wb") as fh:
        return w.finish(fh)
