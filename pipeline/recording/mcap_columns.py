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
        s = np.empty(t.size, dtype=np.uint32)
        for cid in np.unique(c).tolist():
            sel = c == cid
            s[sel] = np.arange(1, int(sel.sum()) + 1)
        return t, c, s, [payloads[i] for i in order.tolist()]

    def finish(self, fh) -> dict[str, int]:
        """Write the whole file to the binary stream ``fh``; return messages per topic."""
        t, c, s, payloads = self._messages()
        n = t.size
        sizes = np.fromiter((len(p) for p in payloads), dtype=np.int64, count=n)
        head = np.zeros(n, dtype=_MESSAGE_HEAD)
        head["op"], head["len"], head["ch"], head["seq"] = int(Opcode.MESSAGE), 22 + sizes, c, s
        head["log"] = head["pub"] = t
        head_bytes = head.tobytes()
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

        # the chunks' records
        bounds, blobs = [], []
        ends = np.cumsum(record_sizes)  # end offset of every record in one long stream
        start = 0
        while start < n:
            before = int(ends[start - 1]) if start else 0
            stop = max(start + 1, int(np.searchsorted(ends, before + self.chunk_bytes, side="right")))
            parts = []
            for i in range(start, stop):
                parts.append(head_bytes[i * hs : (i + 1) * hs])
                parts.append(payloads[i])
            bounds.append((start, stop))
            blobs.append(b"".join(parts))
            start = stop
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
            index_offsets = {}
            cc, tt = c[start:stop], t[start:stop]
            # the chunk's messages grouped by channel, each group in written order (a stable
            # sort: one pass, however many channels the chunk holds)
            by_channel = np.argsort(cc, kind="stable")
            cids, first = np.unique(cc[by_channel], return_index=True)
            for cid, sel in zip(cids.tolist(), np.split(by_channel, first[1:]), strict=True):
                pairs = np.zeros(sel.size, dtype=_PAIR)
                pairs["t"], pairs["off"] = tt[sel], offsets[sel]
                body = struct.pack("<HI", cid, pairs.nbytes) + pairs.tobytes()
                index_offsets[cid] = len(out)
                out += struct.pack("<BQ", int(Opcode.MESSAGE_INDEX), len(body)) + body
            chunk_indexes.append(
                ChunkIndex(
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
