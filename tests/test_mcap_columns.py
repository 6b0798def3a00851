"""The columnar MCAP writer against the mcap package's own Writer and readers (synthetic
messages, not measurements)."""

import io
import struct
import zlib

import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer, Message, MessageIndex
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from pipeline.recording.mcap_columns import ColumnarMcapWriter


def _series():
    rng = np.random.default_rng(3)
    a = np.sort(rng.integers(0, 10**9, 400))
    b = np.arange(0, 10**9, 10**7)  # shares some times with a
    return [
        ("/a", a, [b'{"v":%d}' % i for i in range(a.size)], {"kind": "simulated"}),
        ("/b", b, [b'{"w":%d,"pad":"%s"}' % (i, b"x" * (i % 50)) for i in range(b.size)], {"kind": "measured"}),
        ("/empty", np.zeros(0, np.int64), [], {}),
    ]


def _columnar(chunk_bytes):
    w = ColumnarMcapWriter(library="test", chunk_bytes=chunk_bytes)
    sid = w.register_schema("s", "jsonschema", b"{}")
    for topic, t, payloads, meta in _series():
        w.add_messages(w.register_channel(topic, "json", sid, meta), t, payloads)
    w.add_metadata("provenance", {"k": "v"})
    buf = io.BytesIO()
    counts = w.finish(buf)
    return buf.getvalue(), counts


def _reference():
    """The same messages through mcap's Writer, in log-time order (ties: channel order)."""
    buf = io.BytesIO()
    w = Writer(buf, compression=CompressionType.ZSTD)
    w.start(profile="", library="test")
    sid = w.register_schema("s", "jsonschema", b"{}")
    msgs = []
    for order, (topic, t, payloads, meta) in enumerate(_series()):
        cid = w.register_channel(topic, "json", sid, meta)
        msgs += [(int(x), order, i, cid, p) for i, (x, p) in enumerate(zip(t, payloads, strict=True))]
    seq: dict[int, int] = {}
    for x, _o, _i, cid, p in sorted(msgs):
        seq[cid] = seq.get(cid, 0) + 1
        w.add_message(cid, x, p, x, seq[cid])
    w.add_metadata("provenance", {"k": "v"})
    w.finish()
    return buf.getvalue()


def _decoded(data: bytes, log_time_order: bool):
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    msgs = [
        (ch.topic, m.log_time, m.publish_time, m.sequence, m.data)
        for _s, ch, m in reader.iter_messages(log_time_order=log_time_order)
    ]
    meta = [(m.name, m.metadata) for m in reader.iter_metadata()]
    stats = reader.get_summary().statistics
    return msgs, meta, (stats.message_count, stats.channel_count, dict(stats.channel_message_counts))


@pytest.mark.parametrize("chunk_bytes", [1 << 20, 4096])
def test_same_messages_as_the_mcap_writer(chunk_bytes):
    data, counts = _columnar(chunk_bytes)
    ref = _reference()
    for order in (True, False):
        assert _decoded(data, order) == _decoded(ref, order)
    assert counts == {"/a": 400, "/b": 100, "/empty": 0}


@pytest.mark.parametrize("chunk_bytes", [1 << 20, 4096])
def test_crcs_and_message_indexes_are_right(chunk_bytes):
    data, _ = _columnar(chunk_bytes)
    records = list(StreamReader(io.BytesIO(data), emit_chunks=True, validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert (len(chunks) > 3) == (chunk_bytes < 10000)
    # every message index entry points at a message of its channel and log time
    by_offset: dict[int, object] = {}
    for rec in records:
        if isinstance(rec, Chunk):
            raw = zstandard.ZstdDecompressor().decompress(rec.data, max_output_size=rec.uncompressed_size)
            assert zlib.crc32(raw) == rec.uncompressed_crc
            inner = breakup_chunk(rec)
            by_offset, pos = {}, 0
            for m in inner:
                by_offset[pos] = m
                pos += 9 + struct.unpack_from("<Q", raw, pos + 1)[0]
        elif isinstance(rec, MessageIndex):
            for t, off in rec.records:
                m = by_offset[off]
                assert isinstance(m, Message) and m.channel_id == rec.channel_id and m.log_time == t
    assert any(isinstance(r, DataEnd) and r.data_section_crc != 0 for r in records)
    # the footer's summary CRC covers the summary and the footer up to the CRC field
    footer = next(r for r in records if isinstance(r, Footer))
    body_end = len(data) - 8 - 4  # magic, then the CRC field
    assert zlib.crc32(data[footer.summary_start : body_end]) == footer.summary_crc


def test_bad_input_is_refused():
    w = ColumnarMcapWriter(library="test")
    cid = w.register_channel("/x", "json", 0, {})
    with pytest.raises(ValueError, match="negative"):
        w.add_messages(cid, [-1], [b"{}"])
    with pytest.raises(ValueError, match="one log time per payload"):
        w.add_messages(cid, [1, 2], [b"{}"])
