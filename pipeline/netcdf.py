"""A netCDF file written as a run goes, with memory flat in its length.

The format is netCDF-3 with 64-bit offsets ("CDF-2", the classic data model: Unidata's
*NetCDF Classic Format Specification*): named dimensions, coordinate variables, attributes
such as ``units``; it is read by xarray (its ``scipy`` engine), ``scipy.io.netcdf_file``,
the netCDF library and every tool built on it (ncdump, ncview, Panoply, MATLAB's
``ncread``, ParaView). Classic netCDF stores the data of fixed-size variables before the
records of the one unlimited dimension, with every size in the header; a run learns those
sizes only at its end. So each variable's rows go, as they come, to a spill file of
big-endian doubles beside the final one, and :meth:`NetCDFStream.close` writes the header
and copies the spills in order, a chunk at a time. Readers of the final file only ever see
it complete (it is written inside the run's temporary folder). A result already in memory
(a network's vessels) keeps its rows in memory instead (``spill=False``): the same bytes,
without a spill file per variable.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["NetCDFStream"]

_DIMENSION, _VARIABLE, _ATTRIBUTE = 0x0A, 0x0B, 0x0C
_NC_CHAR, _NC_INT, _NC_DOUBLE = 2, 4, 6
_CHUNK_BYTES = 1 << 20  # copy spills 1 MiB at a time (memory flat)


def _name(s: str) -> bytes:
    b = s.encode("utf-8")
    return struct.pack(">i", len(b)) + b + b"\0" * (-len(b) % 4)


def _attributes(attrs: dict[str, str | float | int]) -> bytes:
    if not attrs:
        return struct.pack(">ii", 0, 0)
    out = [struct.pack(">ii", _ATTRIBUTE, len(attrs))]
    for key, value in attrs.items():
        out.append(_name(key))
        if isinstance(value, str):
            b = value.encode("utf-8")
            out.append(struct.pack(">ii", _NC_CHAR, len(b)) + b + b"\0" * (-len(b) % 4))
        elif isinstance(value, int):
            out.append(struct.pack(">iii", _NC_INT, 1, value))
        else:
            out.append(struct.pack(">iid", _NC_DOUBLE, 1, float(value)))
    return b"".join(out)


@dataclass
class _Var:
    name: str
    dims: tuple[str, ...]
    attrs: dict
    row_values: int  # doubles per row along the first dimension
    rows: int = 0
    spill: Path | None = None
    fh: object = None
    held: list = field(default_factory=list, repr=False)  # the rows, big-endian, without a spill
    keep: np.ndarray | None = field(default=None, repr=False)


class NetCDFStream:
    """A netCDF-3 file of double variables, filled row by row along their first dimension.

    Parameters
    ----------
    path : Path
        The final file (written by :meth:`close`; the spills stand beside it until then).
    dims : dict of str -> int or None
        Dimension lengths; None for a dimension that grows as rows are appended — at most one
        may be netCDF's unlimited (record) dimension, named by ``record``; the others are
        fixed at :meth:`close` to the rows kept.
    record : str or None
        The unlimited dimension.
    attrs : dict
        Global attributes.
    spill : bool
        Rows go to spill files as they come (memory flat in the run's length; the default), or
        stay in memory until :meth:`close` (a result already in memory).
    """

    def __init__(
        self, path: Path, dims: dict[str, int | None], record: str | None = None, attrs=None, spill: bool = True
    ) -> None:
        self.path = Path(path)
        self.dims = dict(dims)
        self.record = record
        self.attrs = dict(attrs or {})
        self.spill = spill
        self.vars: dict[str, _Var] = {}
        if record is not None and dims.get(record, 0) is not None:
            raise ValueError(f"the record dimension {record!r} must grow (length None)")

    def variable(self, name: str, dims: tuple[str, ...], attrs: dict | None = None, data=None) -> None:
        """Declare a variable of doubles; ``data`` fills a variable of fixed dimensions at once."""
        size = 1
        for d in dims[1:]:
            n = self.dims[d]
            if n is None:
                raise ValueError(f"{name}: only the first dimension may grow ({d!r} does)")
            size *= n
        var = _Var(name, tuple(dims), dict(attrs or {}), size)
        self.vars[name] = var
        if data is not None:
            self.append(name, np.asarray(data, dtype=float).reshape((-1,) + tuple(self.dims[d] or 1 for d in dims[1:])))

    def append(self, name: str, rows: np.ndarray) -> None:
        """Append rows (first axis) to a variable."""
        var = self.vars[name]
        data = np.ascontiguousarray(rows, dtype=">f8")
        if data.ndim == 0 or data.size != data.shape[0] * var.row_values:
            raise ValueError(f"{name}: rows of {var.row_values} values expected, got shape {np.shape(rows)}")
        if not self.spill:
            var.held.append(data.reshape(data.shape[0], var.row_values))
        else:
            if var.fh is None:
                var.spill = self.path.parent / f".{self.path.name}.{name}.spill-{os.getpid()}"
                var.fh = open(var.spill, "wb")
            var.fh.write(data.tobytes())  # type: ignore[attr-defined]
        var.rows += data.shape[0]

    def keep_rows(self, name: str, index: np.ndarray) -> None:
        """Write only these rows of a variable (in this order) at :meth:`close`."""
        self.vars[name].keep = np.asarray(index, dtype=int)

    def _length(self, dim: str) -> int:
        n = self.dims[dim]
        if n is not None:
            return n
        lengths = {(v.rows if v.keep is None else v.keep.size) for v in self.vars.values() if v.dims[0] == dim}
        if len(lengths) != 1:
            raise ValueError(f"{self.path}: the variables along {dim!r} have different lengths {sorted(lengths)}")
        return lengths.pop()

    def close(self) -> Path:
        """Write the file: header, fixed-size variables, then the records; remove the spills."""
        for v in self.vars.values():
            if v.fh is not None:
                v.fh.close()  # type: ignore[attr-defined]
        try:
            self._write()
        finally:
            self.discard()
        return self.path

    def discard(self) -> None:
        """Remove the spills (the final file is not written)."""
        for v in self.vars.values():
            if v.fh is not None:
                v.fh.close()  # type: ignore[attr-defined]
            if v.spill is not None and v.spill.exists():
                v.spill.unlink()
            v.held.clear()

    def _write(self) -> None:
        lengths = {d: self._length(d) for d in self.dims}
        # a fixed dimension of length 0 cannot be written in the classic format (0 means
        # "record"): its variables are left out
        dims = [d for d in self.dims if d == self.record or lengths[d] > 0]
        dim_id = {d: i for i, d in enumerate(dims)}
        variables = [v for v in self.vars.values() if all(d in dim_id for d in v.dims)]
        fixed = [v for v in variables if v.dims[0] != self.record]
        records = [v for v in variables if v.dims[0] == self.record]
        n_rec = lengths[self.record] if self.record else 0

        # every part but the variables' begins, once (the header is made twice: its length first)
        top = [b"CDF\x02", struct.pack(">i", n_rec), struct.pack(">ii", _DIMENSION, len(dims))]
        top += [_name(d) + struct.pack(">i", 0 if d == self.record else lengths[d]) for d in dims]
        top += [_attributes(self.attrs), struct.pack(">ii", _VARIABLE, len(variables))]
        heads = [
            _name(v.name)
            + struct.pack(">i", len(v.dims))
            + b"".join(struct.pack(">i", dim_id[d]) for d in v.dims)
            + _attributes(v.attrs)
            + struct.pack(">ii", _NC_DOUBLE, 8 * v.row_values * (1 if v.dims[0] == self.record else lengths[v.dims[0]]))
            for v in variables
        ]

        def header(begins: dict[str, int]) -> bytes:
            tail = [h + struct.pack(">q", begins.get(v.name, 0)) for h, v in zip(heads, variables, strict=True)]
            return b"".join(top + tail)

        begins: dict[str, int] = {}
        pos = len(header({}))
        for v in fixed:
            begins[v.name] = pos
            pos += 8 * v.row_values * lengths[v.dims[0]]
        for v in records:  # a record variable's begin is its slab in the first record
            begins[v.name] = pos
            pos += 8 * v.row_values
        with open(self.path, "wb") as out:
            out.write(header(begins))
            for v in fixed:
                self._copy(v, out)
            if records and n_rec:
                self._interleave(records, n_rec, out)

    @staticmethod
    def _copy(v: _Var, out) -> None:
        if v.held:
            rows = np.concatenate(v.held) if len(v.held) > 1 else v.held[0]
            # (concatenate returns native byte order: back to big-endian)
            out.write((rows if v.keep is None else rows[v.keep]).astype(">f8", copy=False).tobytes())
            return
        if v.spill is None:
            return
        row = 8 * v.row_values
        with open(v.spill, "rb") as fh:
            if v.keep is None:
                while chunk := fh.read(_CHUNK_BYTES):
                    out.write(chunk)
            else:
                for i in v.keep:
                    fh.seek(int(i) * row)
                    out.write(fh.read(row))

    @staticmethod
    def _interleave(records: list[_Var], n_rec: int, out) -> None:
        """Records are stored record by record: each variable's row in turn."""
        if any(v.held for v in records):
            held = [np.concatenate(v.held) if len(v.held) > 1 else v.held[0] for v in records]
            out.write(np.concatenate(held, axis=1).astype(">f8").tobytes())
            return
        per = max(1, _CHUNK_BYTES // (8 * sum(v.row_values for v in records)))
        handles = [open(v.spill, "rb") if v.spill is not None else None for v in records]
        try:
            for start in range(0, n_rec, per):
                n = min(per, n_rec - start)
                parts = []
                for v, fh in zip(records, handles, strict=True):
                    assert fh is not None
                    parts.append(np.frombuffer(fh.read(8 * v.row_values * n), dtype=">f8").reshape(n, v.row_values))
                # (concatenate returns native byte order: back to big-endian)
                out.write(np.concatenate(parts, axis=1).astype(">f8").tobytes())
        finally:
            for fh in handles:
                if fh is not None:
                    fh.close()
