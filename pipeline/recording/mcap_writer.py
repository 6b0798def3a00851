"""The MCAP recording (``recording.mcap``) of a run, for Foxglove and other MCAP tools.

* One channel per quantity, ``/simulated/<label>/<probe>`` and ``/measured/<name>``, with JSON
  messages ``{"timestamp": {"sec", "nsec"}, "value": ...}`` under registered JSON schemas, so
  Foxglove's Plot panel plots every numeric field.
* ``/simulated/<label>/profile_mid``: per output time, the arrays ``r_m``, ``vz_m_s``,
  ``vr_m_s``; ``/simulated/<label>/loop_pressure_diameter``: the last cycle's loop as arrays.
* Metrics and provenance as metadata records; zstd chunks; messages in log-time order
  (log time = simulated time, so t = 0 is the epoch).
"""

from __future__ import annotations

import json

import numpy as np
import orjson
from mcap.writer import CompressionType, Writer

from .content import PROBES_RECORDED, RunContent

__all__ = ["write_mcap", "SCHEMAS"]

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


def _stamp(ns: int) -> str:
    return '{"sec":%d,"nsec":%d}' % divmod(int(ns), 1_000_000_000)


def _floats(a) -> str:
    # orjson writes the shortest round-trip form of each double, like repr, but in C
    return orjson.dumps(np.ascontiguousarray(a, dtype=float), option=orjson.OPT_SERIALIZE_NUMPY).decode()


def write_mcap(content: RunContent, path, provenance_extra: dict | None = None) -> dict[str, int]:
    """Write ``path``; return the number of messages per topic."""
    from .content import SimulatedRun  # noqa: F401  (documentation of the input type)

    messages: list[tuple[int, int, int, bytes]] = []  # (log time, order, channel, data)
    counts: dict[str, int] = {}
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="", library="arterial-fsi-pipeline")
        schema_ids: dict[str, int] = {}

        def schema(name: str, body: dict) -> int:
            key = name + json.dumps(body, sort_keys=True)
            if key not in schema_ids:
                schema_ids[key] = w.register_schema(name, "jsonschema", json.dumps(body, sort_keys=True).encode())
            return schema_ids[key]

        def channel(topic: str, sid: int, meta: dict[str, str]) -> int:
            counts[topic] = 0
            return w.register_channel(topic, "json", sid, meta)

        order = 0
        for label, sim in sorted(content.simulations.items()):
            ns = _ns(sim.time_s)
            stamps = [_stamp(n) for n in ns.tolist()]
            for col, _ in PROBES_RECORDED:
                unit = col.rsplit("_", 1)[-1]
                topic = f"/simulated/{label}/{col}"
                cid = channel(topic, schema(f"pipeline.Scalar.{col}", _scalar_schema(col, unit)), {"kind": "simulated"})
                for n, v in zip(ns, sim.probes[col], strict=True):
                    messages.append(
                        (
                            int(n),
                            order,
                            cid,
                            b'{"timestamp":%s,"value":%s}' % (_stamp(n).encode(), repr(float(v)).encode()),
                        )
                    )
                    order += 1
                counts[topic] = len(ns)
            topic = f"/simulated/{label}/profile_mid"
            cid = channel(topic, schema("pipeline.Profile", SCHEMAS["pipeline.Profile"]), {"kind": "simulated"})
            r = _floats(sim.r_m)
            vz = [_floats(row) for row in sim.vz_mid_m_s]
            vr = [_floats(row) for row in sim.vr_mid_m_s]
            for n, st, a, b in zip(ns.tolist(), stamps, vz, vr, strict=True):
                body = '{"timestamp":%s,"r_m":%s,"vz_m_s":%s,"vr_m_s":%s}' % (st, r, a, b)
                messages.append((n, order, cid, body.encode()))
                order += 1
            counts[topic] = len(ns)
            topic = f"/simulated/{label}/loop_pressure_diameter"
            cid = channel(
                topic, schema("pipeline.Loop", SCHEMAS["pipeline.Loop"]), {"kind": "simulated", "cycle": "last"}
            )
            sel = sim.last_cycle()
            body = '{"timestamp":%s,"diameter_m":%s,"pressure_pa":%s}' % (
                _stamp(ns[-1]),
                _floats(sim.probes["diameter_mid_m"][sel]),
                _floats(sim.probes["pressure_mid_pa"][sel]),
            )
            messages.append((int(ns[-1]), order, cid, body.encode()))
            order += 1
            counts[topic] = 1
        for ref in content.references:
            sim = content.simulations[ref.simulation]
            topic = f"/measured/{ref.name}"
            meta = {"kind": ref.kind, "source": ref.source, "unit": ref.unit}
            cid = channel(topic, schema(f"pipeline.Scalar.{ref.column}", _scalar_schema(ref.column, ref.unit)), meta)
            t = sim.time_s[sim.last_cycle()][[0, -1]]
            for n in _ns(t):
                messages.append(
                    (
                        int(n),
                        order,
                        cid,
                        b'{"timestamp":%s,"value":%s}' % (_stamp(n).encode(), repr(ref.value).encode()),
                    )
                )
                order += 1
            counts[topic] = 2
        for ms in content.measured:
            sim = next(iter(content.simulations.values()))
            topic = f"/measured/{ms.name}"
            cid = channel(
                topic,
                schema(f"pipeline.Scalar.{ms.column}", _scalar_schema(ms.column, ms.column.rsplit("_", 1)[-1])),
                {"kind": ms.kind, "source": ms.source},
            )
            t = sim.in_last_cycle(ms.time_s)
            for n, v in zip(_ns(t), ms.values, strict=True):
                messages.append(
                    (int(n), order, cid, b'{"timestamp":%s,"value":%s}' % (_stamp(n).encode(), repr(float(v)).encode()))
                )
                order += 1
            counts[topic] = len(t)
        messages.sort(key=lambda m: (m[0], m[1]))
        seq: dict[int, int] = {}
        for log_time, _, cid, data in messages:
            seq[cid] = seq.get(cid, 0) + 1
            w.add_message(cid, log_time, data, log_time, seq[cid])
        doc = content.metrics
        for m in doc["metrics"]:
            w.add_metadata(
                f"metric/{m['id']}",
                {
                    k: json.dumps(m[k], sort_keys=True)
                    for k in ("value", "unit", "reference", "compare", "score", "threshold", "threshold_unit", "passed")
                },
            )
        prov = dict(doc["provenance"])
        if provenance_extra:
            prov.update(provenance_extra)
        w.add_metadata("provenance", {k: json.dumps(v, sort_keys=True) for k, v in sorted(prov.items())})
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
        w.finish()
    return counts
