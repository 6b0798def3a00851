"""An MCAP writer that takes whole channels at once.

The ``mcap`` package's ``Writer.add_message`` costs several microseconds of Python per
message, which made the MCAP file the largest part of a recording. Our recordings are known
in full before writing, so this writer takes every channel's messages as arrays, orders them
by log time once, and frames the message and message-index records with NumPy; the records
that occur a few times per file (header, schemas, channels, chunks, chunk indexes, metadata,
statistics, summary offsets, footer) are written by the ``mcap`` package's own record classes.

Layout (MCAP format version 0, https://mcap.dev/spec): magic, header, every schema and
channel, zstd-compressed chunks of about ``chunk_bytes`` uncompressed, each followed by its
message indexes, metadata records, data end (with the data section's CRC), then the summary
(schemas, channels, statistics, chunk indexes, metadata indexes, summary offsets) and the
footer with the summary CRC. The tests read the files back with the ``mcap`` reader
(validating CRCs) and with the independent ``@mcap/core`` reader.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["ColumnarMcapWriter"]

MAGIC = b"\x89MCAP0\r\n"

#: a Message record's fixed part: opcode, record length, channel, sequence, log and publish time
_MESSAGE_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("log", "<u8"), ("pub", "<u8")])
_PAIR = np.dtype([("t", "<u8"), ("off", "<u8")])


@dataclass
class _Channel:
    record: Channel
    log_ns: list[np.ndarray] = field(default_factory=list)
    payloads: list[list[bytes]] = field(default_factory=list)


#: a MessageIndex record's fixed part: opcode, record length, channel, length of its pairs
_INDEX_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("n", "<u4")])
#: an entry of a ChunkIndex's map of message index offsets: channel, offset
_INDEX_OFFSET = np.dtype([("ch", "<u2"), ("off", "<u8")])


def _message_indexes(out: bytearray, cc: np.ndarray, tt: np.ndarray, offsets: np.ndarray) -> dict[int, int]:
    """Append a chunk's MessageIndex records to ``out``, one per channel in channel order,
    each listing (log time, offset in the chunk) of its messages in written order; return
    each channel's record offset in ``out``. All records are framed at once with NumPy (a
    chunk can hold hundreds of channels)."""
    # the chunk's messages grouped by channel, each group in written order (a stable sort)
    by_channel = np.argsort(cc, kind="stable")
    cids, first, counts = np.unique(cc[by_channel], return_index=True, return_counts=True)
    pairs = np.zeros(by_channel.size, dtype=_PAIR)
    pairs["t"], pairs["off"] = tt[by_channel], offsets[by_channel]
    body = pairs.tobytes()
    heads = np.zeros(cids.size, dtype=_INDEX_HEAD)
    heads["op"], heads["ch"], heads["n"] = int(Opcode.MESSAGE_INDEX), cids, _PAIR.itemsize * counts
    heads["len"] = 6 + heads["n"].astype(np.uint64)  # channel (2) and pairs' length (4), then the pairs
    sizes = _INDEX_HEAD.itemsize + _PAIR.itemsize * counts
    at = len(out) + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    edges = (_PAIR.itemsize * np.append(first, by_channel.size)).tolist()
    parts: list[bytes] = [b""] * (2 * cids.size)
    parts[0::2] = heads.view(f"V{_INDEX_HEAD.itemsize}").tolist()
    parts[1::2] = [body[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True)]
    out += b"".join(parts)
    return dict(zip(cids.tolist(), at.tolist(), strict=True))


class _ChunkIndex(ChunkIndex):
    """The ``mcap`` package's ChunkIndex, its map of message index offsets packed by NumPy
    (the package writes it entry by entry: hundreds per chunk)."""

    def write(self, stream: RecordBuilder) -> None:
        entries = np.zeros(len(self.message_index_offsets), dtype=_INDEX_OFFSET)
        entries["ch"] = list(self.message_index_offsets)
        entries["off"] = list(self.message_index_offsets.values())
        stream.start_record(Opcode.CHUNK_INDEX)
        stream.write(
            struct.pack(
                "<QQQQI",
                self.message_start_time,
                self.message_end_time,
                self.chunk_start_offset,
                self.chunk_length,
                entries.nbytes,
            )
        )
        stream.write(entries.tobytes())
        stream.write8(self.message_index_length)
        stream.write_prefixed_string(self.compression)
        stream.write(struct.pack("<QQ", self.compressed_size, self.uncompressed_size))
        stream.finish_record()


class ColumnarMcapWriter:
    """Collect schemas, channels, whole message series and metadata; write them in
    :meth:`finish`.

    Parameters
    ----------
    library : str
        The header's library field.
    chunk_bytes : int
        Target uncompressed size of a chunk [bytes].
    """

    def __init__(self, library: str, profile: str = "", chunk_bytes: int = 1 << 20) -> None:
        self.library, self.profile, self.chunk_bytes = library, profile, chunk_bytes
        self._schemas: list[Schema] = []
        self._channels: list[_Channel] = []
        self._metadata: list[Metadata] = []

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema; return its id (1, 2, ...)."""
        self._schemas.append(Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data))
        return len(self._schemas)

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """Add a channel; return its id (1, 2, ...)."""
        cid = len(self._channels) + 1
        self._channels.append(_Channel(Channel(cid, topic, message_encoding, metadata, schema_id)))
        return cid

    def add_messages(self, channel_id: int, log_time_ns, payloads: list[bytes]) -> None:
        """Add messages of one channel (publish time = log time) [ns]."""
        t = np.asarray(log_time_ns, dtype=np.int64)
        if t.shape != (len(payloads),):
            raise ValueError("one log time per payload is needed")
        if t.size and t.min() < 0:
            raise ValueError("MCAP log times are unsigned: negative time")
        ch = self._channels[channel_id - 1]
        ch.log_ns.append(t)
        ch.payloads.append(list(payloads))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._metadata.append(Metadata(name=name, metadata=data))

    # -------------------------------------------------------------------------------------
    def _messages(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[bytes]]:
        """All messages in log-time order (ties: channel order, then insertion order): log
        times, channel ids, sequence numbers (per channel, in written order) and payloads."""
        times, chans, payloads = [], [], []
        for ch in self._channels:
            for t, p in zip(ch.log_ns, ch.payloads, strict=True):
                times.append(t)
                chans.append(np.full(t.size, ch.record.id, dtype=np.uint16))
                payloads.extend(p)
        t = np.concatenate(times) if times else np.zeros(0, np.int64)
        c = np.concatenate(chans) if chans else np.zeros(0, np.uint16)
        order = np.argsort(t, kind="stable")  # the concatenation is in (channel, insertion) order
        t, c = t[order], c[order]
        # sequence numbers: each message's rank among its channel's, in one stable sort (a
        # pass per channel costs channels x messages)
        by_channel = np.argsort(c, kind="stable")
        first = np.searchsorted(c[by_channel], c[by_channel], side="left")
        s = np.empty(t.size, dtype=np.uint32)
        s[by_channel] = np.arange(1, t.size + 1) - first
        ordered = np.empty(len(payloads), dtype=object)
        ordered[:] = payloads
        return t, c, s, ordered[order].tolist()

    def finish(self, fh) -> dict[str, int]:
        """Write the whole file to the binary stream ``fh``; return messages per topic."""
        t, c, s, payloads = self._messages()
        n = t.size
        sizes = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
        head = np.zeros(n, dtype=_MESSAGE_HEAD)
        head["op"], head["len"], head["ch"], head["seq"] = int(Opcode.MESSAGE), 22 + sizes, c, s
        head["log"] = head["pub"] = t
        hs = _MESSAGE_HEAD.itemsize
        record_sizes = hs + sizes

        out = bytearray(MAGIC)
        rb = RecordBuilder()
        Header(profile=self.profile, library=self.library).write(rb)
        for sc in self._schemas:
            sc.write(rb)
        for ch in self._channels:
            ch.record.write(rb)
        out += rb.end()

        # the chunks' records: every message's fixed part and its payload, interleaved (one
        # list, joined per chunk: no Python loop over the messages)
        framed: list[bytes] = [b""] * (2 * n)
        framed[0::2] = head.view(f"V{hs}").tolist()  # a void scalar's item is its bytes
        framed[1::2] = payloads
        bounds, blobs = [], []
        ends = np.cumsum(record_sizes)  # end offset of every record in one long stream
        start = 0
        while start < n:
            before = int(ends[start - 1]) if start else 0
            stop = max(start + 1, int(np.searchsorted(ends, before + self.chunk_bytes, side="right")))
            bounds.append((start, stop))
            blobs.append(b"".join(framed[2 * start : 2 * stop]))
            start = stop
        del framed
        # level 1: for this JSON of doubles both faster and smaller than the default 3
        compressor = zstandard.ZstdCompressor(level=1)
        compressed = [compressor.compress(b) for b in blobs]
        chunk_indexes: list[ChunkIndex] = []
        for (start, stop), chunk_records, packed in zip(bounds, blobs, compressed, strict=True):
            offsets = np.concatenate([[0], np.cumsum(record_sizes[start:stop])[:-1]])
            chunk = Chunk(
                message_start_time=int(t[start]),
                message_end_time=int(t[stop - 1]),
                uncompressed_size=len(chunk_records),
                uncompressed_crc=zlib.crc32(chunk_records),
                compression="zstd",
                data=packed,
            )
            chunk_start = len(out)
            chunk.write(rb)
            out += rb.end()
            chunk_length = len(out) - chunk_start
            index_start = len(out)
            index_offsets = _message_indexes(out, c[start:stop], t[start:stop], offsets)
            chunk_indexes.append(
                _ChunkIndex(
                    message_start_time=chunk.message_start_time,
                    message_end_time=chunk.message_end_time,
                    chunk_start_offset=chunk_start,
                    chunk_length=chunk_length,
                    message_index_offsets=index_offsets,
                    message_index_length=len(out) - index_start,
                    compression=chunk.compression,
                    compressed_size=len(chunk.data),
                    uncompressed_size=chunk.uncompressed_size,
                )
            )

        metadata_indexes = []
        for md in self._metadata:
            offset = len(out)
            md.write(rb)
            out += rb.end()
            metadata_indexes.append(MetadataIndex(offset=offset, length=len(out) - offset, name=md.name))
        DataEnd(data_section_crc=zlib.crc32(out)).write(rb)
        out += rb.end()

        per_id = {ch.record.id: int(sum(len(p) for p in ch.payloads)) for ch in self._channels}
        stats = Statistics(
            message_count=n,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=len(self._metadata),
            chunk_count=len(chunk_indexes),
            message_start_time=int(t[0]) if n else 0,
            message_end_time=int(t[-1]) if n else 0,
            channel_message_counts={cid: k for cid, k in per_id.items() if k},
        )
        summary_start = len(out)
        summary = bytearray()
        offsets_records = []
        groups: list[tuple[Opcode, Sequence[McapRecord]]] = [
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, [ch.record for ch in self._channels]),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, chunk_indexes),
            (Opcode.METADATA_INDEX, metadata_indexes),
        ]
        for opcode, records in groups:
            if not records:
                continue
            group_start = summary_start + len(summary)
            for rec in records:
                rec.write(rb)
            summary += rb.end()
            offsets_records.append(SummaryOffset(opcode, group_start, summary_start + len(summary) - group_start))
        summary_offset_start = summary_start + len(summary)
        for so in offsets_records:
            so.write(rb)
        summary += rb.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", int(Opcode.FOOTER), 20, summary_start, summary_offset_start), crc)
        out += summary
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(rb)
        out += rb.end()
        out += MAGIC
        fh.write(out)
        return {ch.record.topic: per_id[ch.record.id] for ch in self._channels}
