"""``passes.csv`` and ``passes.parquet``: one row per pass, contract columns first.

The contract's columns come first in ``CONTRACT_COLUMNS`` order; further
columns (indicators, 1-DOF reading, advice...) follow in order of first
appearance. An empty value (NaN or None) is an empty CSV field and a null in
Parquet. Floats are printed with 10 significant digits, so a rerun over the
same inputs gives the same bytes.

Each Parquet field carries its ``unit`` and ``description`` from
:mod:`pipeline.outputs.tables.columns` as field metadata, and the schema carries
pandas metadata so that ``pd.read_parquet`` gives yes/no columns as the
nullable ``boolean`` dtype (not ``object`` when a value is empty) and
whole-number columns that may be empty as ``Int64``. ``t_start_utc`` and
``t_end_utc`` are ISO 8601 text in CSV and UTC timestamps in Parquet.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...results.fit import CONTRACT_COLUMNS, PassResult
from ..files import atomic_path, atomic_write_text
from .columns import BY_NAME, UTC_COLUMNS, describe

FLOAT_FORMAT = "{:.10g}"
#: Columns whose type is fixed by the contract (others are inferred).
INT_COLUMNS = ("pass",)
STRING_COLUMNS = ("source", "status", "message")
#: Epoch times before this (1990-01-01) are not a clock's absolute time but a
#: count from the start of the record (a CSV export's time_s): no UTC time.
ABSOLUTE_AFTER_NS = 631_152_000 * 10**9
UTC_TYPE = pa.timestamp("us", tz="UTC")


def utc_text(t0_ns: int | None, t_s: float) -> str | None:
    """ISO 8601 UTC time of ``t_s`` seconds after ``t0_ns`` (µs), or None when the
    log's clock is not absolute."""
    if t0_ns is None or t0_ns < ABSOLUTE_AFTER_NS or not math.isfinite(t_s):
        return None
    t = dt.datetime(1970, 1, 1, tzinfo=dt.UTC) + dt.timedelta(
        microseconds=round(t0_ns / 1e3 + t_s * 1e6))
    return t.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def pass_row(result: PassResult, t0_ns: int | None = None) -> dict[str, object]:
    """The table row of one pass: ``result.row`` with its identity columns ensured.

    With ``t0_ns`` (the recording's epoch time of its time zero) the row also
    gets ``t_start_utc`` and ``t_end_utc``, right after the contract's columns.
    """
    row = dict(result.row)
    row.setdefault("source", result.source)
    row.setdefault("pass", result.pass_no)
    row.setdefault("status", result.status)
    row.setdefault("message", result.message)
    if t0_ns is None:
        return row
    first = {c: row.pop(c) for c in CONTRACT_COLUMNS if c in row}
    utc = {"t_start_utc": utc_text(t0_ns, float(first.get("t_start_s", math.nan))),
           "t_end_utc": utc_text(t0_ns, float(first.get("t_end_s", math.nan)))}
    return {**first, **utc, **row}


def columns_of(rows: Iterable[Mapping[str, object]]) -> list[str]:
    """Contract columns, then every other key in order of first appearance."""
    cols = list(CONTRACT_COLUMNS)
    seen = set(cols)
    for row in rows:
        for key in row:
            if key not in seen:
                seen.add(key)
                cols.append(key)
    return cols


def _is_empty(v: object) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def _plain(v: object) -> object:
    """numpy scalars to Python scalars."""
    return v.item() if isinstance(v, np.generic) else v


def column_type(name: str, values: Sequence[object]) -> pa.DataType:
    """Arrow type of a column: fixed for the contract's identity columns, else inferred."""
    if name in INT_COLUMNS:
        return pa.int64()
    if name in STRING_COLUMNS:
        return pa.string()
    if name in UTC_COLUMNS:
        return UTC_TYPE
    present = [_plain(v) for v in values if not _is_empty(_plain(v))]
    if not present:
        return pa.float64()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def _cell(v: object, typ: pa.DataType) -> str:
    v = _plain(v)
    if _is_empty(v):
        return ""
    if typ == pa.float64():
        return FLOAT_FORMAT.format(float(v))
    if typ == pa.bool_():
        return "true" if v else "false"
    return str(v)


def _arrow_value(v: object, typ: pa.DataType) -> object:
    v = _plain(v)
    if _is_empty(v):
        return None
    if typ == pa.float64():
        return float(v)
    if typ == pa.int64():
        return int(v)
    if typ == pa.bool_():
        return bool(v)
    if typ == UTC_TYPE:
        return dt.datetime.fromisoformat(str(v))
    return str(v)


def table_columns(rows: Sequence[Mapping[str, object]]) -> tuple[list[str], list[pa.DataType]]:
    cols = columns_of(rows)
    types = [column_type(c, [r.get(c) for r in rows]) for c in cols]
    return cols, types


def csv_text(rows: Sequence[Mapping[str, object]]) -> str:
    """The CSV text of the rows: header, then one line per row, ``\\n`` line ends."""
    cols, types = table_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c), t) for c, t in zip(cols, types, strict=True)])
    return buf.getvalue()


def _field(name: str, typ: pa.DataType) -> pa.Field:
    unit, description = describe(name)
    return pa.field(name, typ, nullable=True,
                    metadata={"unit": unit, "description": description})


def _pandas_metadata(cols: list[str], types: list[pa.DataType]) -> bytes:
    """pandas metadata naming the nullable dtypes of the yes/no and whole-number
    columns, so ``pd.read_parquet`` restores them (other columns as inferred)."""
    ext = []
    for c, t in zip(cols, types, strict=True):
        want = BY_NAME[c].pandas if c in BY_NAME else ""
        if t == pa.bool_() or (t == pa.int64() and want == "Int64"):
            dtype = "boolean" if t == pa.bool_() else "Int64"
            ext.append({"name": c, "field_name": c, "pandas_type": str(t), "numpy_type": dtype,
                        "metadata": None})
    return json.dumps({"index_columns": [], "column_indexes": [], "columns": ext,
                       "creator": {"library": "pyarrow", "version": pa.__version__}}).encode()


def arrow_table(rows: Sequence[Mapping[str, object]]) -> pa.Table:
    """The rows as a pyarrow Table with typed, nullable, described columns."""
    cols, types = table_columns(rows)
    arrays = [pa.array([_arrow_value(r.get(c), t) for r in rows], type=t)
              for c, t in zip(cols, types, strict=True)]
    schema = pa.schema([_field(c, t) for c, t in zip(cols, types, strict=True)],
                       metadata={"pandas": _pandas_metadata(cols, types)})
    return pa.Table.from_arrays(arrays, schema=schema)


def write_tables(out_dir: str | os.PathLike, rows: Sequence[Mapping[str, object]]) -> None:
    """Write ``passes.csv`` and ``passes.parquet`` into ``out_dir``, atomically."""
    out_dir = os.fspath(out_dir)
    atomic_write_text(os.path.join(out_dir, "passes.csv"), csv_text(rows))
    with atomic_path(os.path.join(out_dir, "passes.parquet")) as tmp:
        pq.write_table(arrow_table(rows), tmp, compression="zstd")
