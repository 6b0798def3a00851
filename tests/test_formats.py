"""The file formats of run folders: the streaming netCDF writer and the Parquet tables read
back exactly by independent readers (scipy's netCDF reader, xarray, pyarrow)."""

import numpy as np
import pyarrow.parquet as pq
import pytest
import xarray as xr
from scipy.io import netcdf_file

from pipeline.netcdf import NetCDFStream
from pipeline.tables import TableStream, export_csv, read_csv, read_table


def _stream(path, n_rec=1000, n_fields=4, block=7, spill=True):
    rng = np.random.default_rng(1)
    eta = rng.normal(size=(n_rec, 5))
    vz = rng.normal(size=(n_fields, 3, 5))
    dims = {"time_s": None, "z_m": 5, "r_m": 3, "field_time_s": None}
    s = NetCDFStream(path, dims, "time_s", {"title": "t"}, spill=spill)
    s.variable("z_m", ("z_m",), {"units": "m"}, data=np.linspace(0, 1, 5))
    s.variable("r_m", ("r_m",), {"units": "m"}, data=np.array([0.0, 0.5, 1.0]))
    s.variable("time_s", ("time_s",), {"units": "s"})
    s.variable("eta_zt_m", ("time_s", "z_m"), {"units": "m", "long_name": "displacement"})
    s.variable("field_time_s", ("field_time_s",), {"units": "s"})
    s.variable("vz_m_s", ("field_time_s", "r_m", "z_m"), {"units": "m s-1"})
    for i in range(0, n_rec, block):
        s.append("time_s", np.arange(i, min(i + block, n_rec)) * 0.01)
        s.append("eta_zt_m", eta[i : i + block])
    for j in range(n_fields):
        s.append("field_time_s", np.array([float(j)]))
        s.append("vz_m_s", vz[j][None])
    return s, eta, vz


def test_netcdf_stream_reads_back_exactly_in_scipy_and_xarray(tmp_path):
    s, eta, vz = _stream(tmp_path / "f.nc")
    s.keep_rows("field_time_s", [1, 3])
    s.keep_rows("vz_m_s", [1, 3])
    s.close()
    assert [p.name for p in tmp_path.iterdir()] == ["f.nc"]  # the spills are gone
    with netcdf_file(tmp_path / "f.nc", mmap=False) as nc:
        assert nc.version_byte == 2
        assert np.array_equal(nc.variables["eta_zt_m"][:], eta)
        assert np.array_equal(nc.variables["vz_m_s"][:], vz[[1, 3]])
        assert np.array_equal(nc.variables["time_s"][:], np.arange(1000) * 0.01)
        assert nc.variables["eta_zt_m"].units == b"m"
    ds = xr.open_dataset(tmp_path / "f.nc", engine="scipy")
    assert ds["eta_zt_m"].dims == ("time_s", "z_m") and ds.attrs["title"] == "t"
    assert ds["vz_m_s"].attrs["units"] == "m s-1"
    assert np.array_equal(ds["field_time_s"].values, [1.0, 3.0])
    assert np.array_equal(ds["eta_zt_m"].sel(z_m=0.5).values, eta[:, 2])


def test_netcdf_held_in_memory_is_the_spilled_file_byte_for_byte(tmp_path):
    """A result already in memory (spill=False: no spill files) writes the same bytes, rows
    kept and appended in many blocks included."""
    files = []
    for spill in (True, False):
        s, _, _ = _stream(tmp_path / f"{spill}.nc", spill=spill)
        if not spill:
            assert not [p for p in tmp_path.iterdir() if "spill" in p.name]
        s.keep_rows("field_time_s", [3, 1])
        s.keep_rows("vz_m_s", [3, 1])
        files.append(s.close().read_bytes())
    assert files[0] == files[1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["False.nc", "True.nc"]


def test_netcdf_without_field_times_leaves_their_variables_out(tmp_path):
    s, eta, _ = _stream(tmp_path / "f.nc", n_fields=0)
    s.close()
    ds = xr.open_dataset(tmp_path / "f.nc", engine="scipy")
    assert "vz_m_s" not in ds and "field_time_s" not in ds.dims
    assert np.array_equal(ds["eta_zt_m"].values, eta)


def test_netcdf_refuses_rows_of_the_wrong_size_and_discard_leaves_nothing(tmp_path):
    s, _, _ = _stream(tmp_path / "f.nc", n_rec=10)
    with pytest.raises(ValueError, match="rows of 5 values"):
        s.append("eta_zt_m", np.zeros((2, 4)))
    s.discard()
    assert list(tmp_path.iterdir()) == []


def test_parquet_table_in_row_groups_reads_back_exactly_with_units(tmp_path):
    rng = np.random.default_rng(2)
    data = rng.normal(size=(1000, 3)) * np.array([1e-6, 1e4, 1.0])
    t = TableStream(tmp_path / "t.parquet", ["eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s"], rows_per_group=256)
    for i in range(0, 1000, 64):
        t.append(data[i : i + 64])
    t.close()
    f = pq.ParquetFile(tmp_path / "t.parquet")
    assert f.num_row_groups == 4  # 256, 256, 256 and the rest: memory holds one group
    assert f.schema_arrow.field("pressure_mid_pa").metadata == {b"unit": b"Pa"}
    back = read_table(tmp_path / "t.parquet")
    assert all(np.array_equal(back[c], data[:, i]) for i, c in enumerate(back))


def test_parquet_columns_named_plain_are_stored_uncompressed_and_read_back_exactly(tmp_path):
    rng = np.random.default_rng(3)
    data = np.column_stack([np.repeat(np.arange(50.0), 4), rng.normal(size=200)])
    t = TableStream(tmp_path / "t.parquet", ["time_s", "vz_m_s"], uncompressed=("vz_m_s",))
    t.append(data)
    t.close()
    meta = pq.ParquetFile(tmp_path / "t.parquet").metadata.row_group(0)
    assert [meta.column(i).compression for i in range(2)] == ["ZSTD", "UNCOMPRESSED"]
    back = read_table(tmp_path / "t.parquet")
    assert np.array_equal(back["time_s"], data[:, 0]) and np.array_equal(back["vz_m_s"], data[:, 1])
    export_csv(tmp_path / "t.parquet", tmp_path / "t.csv")
    csv = read_csv(tmp_path / "t.csv")
    assert all(np.array_equal(csv[c], data[:, i]) for i, c in enumerate(csv))


def test_parquet_rows_given_by_column_are_the_rows_given_by_row(tmp_path):
    """append_columns (a table held by column) writes the same table, row groups included, as
    append of its rows; columns of unequal length are refused."""
    rng = np.random.default_rng(4)
    data = rng.normal(size=(700, 3))
    names = ["time_s", "eta_mid_m", "pressure_mid_pa"]
    by_row = TableStream(tmp_path / "rows.parquet", names, rows_per_group=256)
    by_col = TableStream(tmp_path / "cols.parquet", names, rows_per_group=256)
    for i in range(0, 700, 100):
        by_row.append(data[i : i + 100])
        by_col.append_columns([data[i : i + 100, j] for j in range(3)])
    by_row.close(), by_col.close()
    a, b = (pq.ParquetFile(tmp_path / f) for f in ("rows.parquet", "cols.parquet"))
    assert a.num_row_groups == b.num_row_groups == 3
    assert [a.metadata.row_group(g).num_rows for g in range(3)] == [b.metadata.row_group(g).num_rows for g in range(3)]
    assert read_table(tmp_path / "rows.parquet").keys() == read_table(tmp_path / "cols.parquet").keys()
    assert all(np.array_equal(read_table(tmp_path / "cols.parquet")[c], data[:, j]) for j, c in enumerate(names))
    t = TableStream(tmp_path / "bad.parquet", names)
    with pytest.raises(ValueError, match="3 columns of one length"):
        t.append_columns([data[:5, 0], data[:5, 1], data[:4, 2]])
