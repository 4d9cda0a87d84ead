"""The column table: every written column described, the docs generated from it,
Parquet field metadata and the dtypes a pandas user gets."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from pipeline.fit.passfit import EXTRA_COLUMNS
from pipeline.outputs.tables import columns
from pipeline.outputs.tables.passes import pass_row, utc_text, write_tables
from pipeline.results.fit import CONTRACT_COLUMNS

REPO = Path(__file__).resolve().parents[3]
T0_NS = 1_781_690_000_000_000_000  # 2026-06-17T10:33:20Z


def test_every_column_written_is_documented():
    written = [*CONTRACT_COLUMNS, "t_start_utc", "t_end_utc", *EXTRA_COLUMNS]
    assert columns.undocumented(written) == []
    for name in written:
        assert columns.describe(name)[1], name


def test_docs_outputs_md_is_generated_from_the_table():
    assert (REPO / "docs" / "outputs.md").read_text() == columns.markdown(), (
        "docs/outputs.md is stale: run python -m pipeline.outputs.tables.columns --write docs/outputs.md")


def test_parquet_fields_carry_unit_and_description(tmp_path, file_result):
    rows = [pass_row(p.result, T0_NS) for p in file_result.passes]
    rows[0]["not_in_the_table"] = 1.5  # still written, with an empty description
    write_tables(tmp_path, rows)
    schema = pq.read_schema(tmp_path / "passes.parquet")
    k1 = schema.field("k1_n_per_m").metadata
    assert k1[b"unit"] == b"N/m" and b"soil stiffness" in k1[b"description"]
    assert schema.field("not_in_the_table").metadata == {b"unit": b"", b"description": b""}


def test_utc_columns_follow_the_contract_columns(tmp_path, file_result):
    rows = [pass_row(p.result, T0_NS) for p in file_result.passes]
    assert list(rows[0])[:len(CONTRACT_COLUMNS) + 2] == [*CONTRACT_COLUMNS, "t_start_utc",
                                                         "t_end_utc"]
    t_start = float(rows[0]["t_start_s"])
    assert rows[0]["t_start_utc"] == utc_text(T0_NS, t_start)
    write_tables(tmp_path, rows)
    df = pd.read_parquet(tmp_path / "passes.parquet")
    assert str(df["t_start_utc"].dtype) == "datetime64[us, UTC]"
    want = pd.Timestamp(T0_NS, unit="ns", tz="UTC") + pd.Timedelta(seconds=t_start)
    assert abs(df["t_start_utc"].iloc[0] - want) <= pd.Timedelta(microseconds=1)
    csv = pd.read_csv(tmp_path / "passes.csv", parse_dates=["t_start_utc"])
    assert csv["t_start_utc"].iloc[0] == df["t_start_utc"].iloc[0]


def test_a_clock_counted_from_the_start_gives_no_utc_time():
    # a CSV export's time_s: t0_ns is seconds from the start, not an epoch time
    assert utc_text(round(0.0 * 1e9), 12.5) is None
    assert utc_text(T0_NS, math.nan) is None


def test_pandas_gets_nullable_booleans_not_object(tmp_path, file_result):
    rows = [pass_row(p.result, T0_NS) for p in file_result.passes]
    rows[0]["isolation_ok"], rows[1]["isolation_ok"] = True, math.nan
    rows[0]["post_resonance_ok"], rows[1]["post_resonance_ok"] = False, True
    rows[0]["n_frames_used"], rows[1]["n_frames_used"] = 237, math.nan
    write_tables(tmp_path, rows)
    df = pd.read_parquet(tmp_path / "passes.parquet")
    assert str(df["isolation_ok"].dtype) == "boolean"
    assert df["isolation_ok"].iloc[0] and df["isolation_ok"].isna().iloc[1]
    assert str(df["post_resonance_ok"].dtype) == "boolean"
    assert str(df["n_frames_used"].dtype) == "Int64" and df["n_frames_used"].iloc[0] == 237
    assert str(df["pass"].dtype) == "int64" and str(df["k1_n_per_m"].dtype) == "float64"
    # the CSV, read as docs/outputs.md says, gives the same dtypes
    csv = pd.read_csv(tmp_path / "passes.csv", dtype_backend="numpy_nullable",
                      parse_dates=["t_start_utc", "t_end_utc"])
    assert str(csv["isolation_ok"].dtype) == "boolean" and csv["isolation_ok"].isna().iloc[1]
    assert str(csv["n_frames_used"].dtype) == "Int64"
