"""Tables of doubles as Parquet files written as a run goes, read back exactly, and
exported to CSV.

A :class:`TableStream` is any table of named double columns whose names carry their unit
(the probes of a simulation, the long form of its profiles, the probes of one vessel of a
network): rows arrive in blocks and leave in row groups of about :data:`ROW_GROUP_BYTES`, so memory
holds one row group whatever the length of the run. Each column's unit is also in
the file, as the field metadata ``unit`` (:func:`pipeline.units.unit_of_column`). Parquet is
read by pandas, polars, pyarrow, DuckDB, R's arrow, MATLAB's ``parquetread`` and Spark; the
doubles are stored as they are (no rounding), compressed with zstd, except the columns a
table names as not worth it (a velocity profile's doubles shrink by 7 % for twice the
writing time: they are stored plain).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ROW_GROUP_BYTES", "TableStream", "read_table", "write_table", "write_csv", "read_csv", "export_csv"]

#: the doubles of one row group [bytes]: large enough for fast column reads, small enough
#: that the buffered rows (and their copies while a group is written) stay a few MB
ROW_GROUP_BYTES = 1 << 20


class TableStream:
    """A Parquet file of double columns, appended block by block.

    Parameters
    ----------
    path : Path
        The file (complete only after :meth:`close`; write it inside a temporary folder).
    columns : sequence of str
        Column names, units in the names.
    rows_per_group : int, optional
        Rows buffered before a row group is written (default: :data:`ROW_GROUP_BYTES` of
        them, at least 1024).
    uncompressed : sequence of str, optional
        Columns stored without compression (the others with zstd).
    """

    def __init__(self, path: Path, columns, rows_per_group: int | None = None, uncompressed=()) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        from .units import unit_of_column

        self.path = Path(path)
        self.columns = list(columns)
        self.rows_per_group = rows_per_group or max(1024, ROW_GROUP_BYTES // (8 * max(1, len(self.columns))))

        def unit(c: str) -> bytes:
            try:
                return unit_of_column(c).encode()
            except (KeyError, ValueError):
                return b"-"

        self.schema = pa.schema(
            [pa.field(c, pa.float64(), nullable=False, metadata={"unit": unit(c)}) for c in self.columns]
        )
        self._pa = pa
        plain = set(uncompressed)
        self._writer = pq.ParquetWriter(
            self.path,
            self.schema,
            compression={c: "none" if c in plain else "zstd" for c in self.columns},
            compression_level={c: 1 for c in self.columns if c not in plain},
            use_dictionary=False,
            write_statistics=False,
        )
        self._buffer: list[list[np.ndarray]] = []  # blocks of rows, each as its columns
        self._buffered = 0
        self.rows = 0

    def append(self, block: np.ndarray) -> None:
        """Append rows, shape (n, n_columns)."""
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != len(self.columns):
            raise ValueError(f"{self.path.name}: rows of {len(self.columns)} columns expected, got {block.shape}")
        self._add([block[:, i] for i in range(block.shape[1])], block.shape[0])

    def append_columns(self, columns) -> None:
        """Append rows given as their columns (n_columns arrays of n values each): a table
        already held by column is not interleaved into rows and split again."""
        cols = [np.asarray(c, dtype=float).ravel() for c in columns]
        n = cols[0].size if cols else 0
        if len(cols) != len(self.columns) or any(c.size != n for c in cols):
            raise ValueError(
                f"{self.path.name}: {len(self.columns)} columns of one length expected, got {[c.size for c in cols]}"
            )
        self._add(cols, n)

    def _add(self, cols: list[np.ndarray], n: int) -> None:
        self._buffer.append(cols)
        self._buffered += n
        self.rows += n
        if self._buffered >= self.rows_per_group:
            self._flush()

    def _flush(self) -> None:
        if not self._buffer:
            return
        blocks, self._buffer, self._buffered = self._buffer, [], 0
        pa = self._pa
        cols = [
            np.concatenate([b[i] for b in blocks]) if len(blocks) > 1 else blocks[0][i]
            for i in range(len(self.columns))
        ]
        n = cols[0].size
        # from the buffers: pa.array() would import pandas (to ask whether this is a Series)
        arrays = [pa.Array.from_buffers(pa.float64(), n, [None, pa.py_buffer(np.ascontiguousarray(c))]) for c in cols]
        self._writer.write_table(self._pa.Table.from_arrays(arrays, schema=self.schema), row_group_size=n)

    def close(self) -> Path:
        """Write the last row group and the footer."""
        self._flush()
        self._writer.close()
        return self.path


def write_table(path: Path, columns: dict[str, np.ndarray]) -> Path:
    """A whole table at once (:class:`TableStream` with one block)."""
    names = list(columns)
    t = TableStream(path, names)
    if names:
        t.append_columns([columns[c] for c in names])
    return t.close()


def _floats(column) -> np.ndarray:
    """A Parquet column read (a pyarrow ChunkedArray) as a writable float array, the same
    numbers. A float64 column without nulls, as every table here is written, is copied from its
    buffers: pyarrow's to_numpy imports pandas (about half a second, which a reader with no
    other use for pandas, `pipeline export`, spent on it); any other column goes through
    to_numpy."""
    import pyarrow as pa

    chunks = column.chunks
    if not all(c.type == pa.float64() and c.null_count == 0 for c in chunks):
        return np.array(column.to_numpy(), dtype=float)
    parts = [np.frombuffer(c.buffers()[1], dtype="<f8", count=len(c), offset=8 * c.offset) for c in chunks]
    return np.concatenate(parts).astype(float, copy=False) if parts else np.zeros(0)


def read_table(path: Path, columns: list[str] | None = None) -> dict[str, np.ndarray]:
    """The columns of a Parquet table as (writable) float arrays, exactly as written. Raises
    OSError or ValueError (pyarrow's ArrowInvalid) for a file that is not a readable Parquet
    table."""
    import pyarrow.parquet as pq

    # one file, read as a file: pq.read_table would import pyarrow.dataset (about 0.4 s)
    with pq.ParquetFile(path) as f:
        missing = [c for c in columns or () if c not in f.schema_arrow.names]
        if missing:
            raise ValueError(f"{path}: no column {missing[0]!r}")
        table = f.read(columns=columns)
    return {name: _floats(table.column(name)) for name in table.column_names}


def write_csv(path: Path, columns: list[str], data: np.ndarray, append: bool = False) -> None:
    """Columns of doubles as CSV, each in its shortest form that reads back to the same
    double (orjson's, in C): the export holds the results exactly. ``append`` adds rows to
    a file this function started (no header)."""
    import orjson

    body = orjson.dumps(np.ascontiguousarray(data, dtype=float), option=orjson.OPT_SERIALIZE_NUMPY)
    with open(path, "ab" if append else "wb") as fh:
        if not append:
            fh.write((",".join(columns) + "\n").encode())
        if data.shape[0]:
            # [[a,b],[c,d]] -> a,b\nc,d\n
            fh.write(body[2:-2].replace(b"],[", b"\n") + b"\n")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The columns of a numeric CSV as :func:`write_csv` writes it (a header line, then rows
    of doubles): parsed in C by orjson, exactly. Raises ValueError on anything else."""
    import orjson

    with open(path, "rb") as fh:
        header = fh.readline().decode().strip().split(",")
        body = fh.read().strip()
    if not body:
        return {c: np.zeros(0) for c in header}
    data = np.array(orjson.loads(b"[[" + body.replace(b"\n", b"],[") + b"]]"), dtype=float)
    if data.ndim != 2 or data.shape[1] != len(header):
        raise ValueError(f"{path}: expected {len(header)} numeric columns in every row")
    return {c: data[:, i] for i, c in enumerate(header)}


def export_csv(parquet: Path, csv: Path) -> Path:
    """A Parquet table as CSV, one row group at a time (memory flat in the table's length)."""
    import pyarrow.parquet as pq

    f = pq.ParquetFile(parquet)
    names = f.schema_arrow.names
    write_csv(csv, names, np.zeros((0, len(names))))
    for g in range(f.num_row_groups):
        t = f.read_row_group(g)
        write_csv(csv, names, np.column_stack([_floats(t.column(c)) for c in names]), append=True)
    return csv
