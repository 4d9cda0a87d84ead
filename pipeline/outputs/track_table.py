"""``k1_track.parquet`` and ``k1_track.csv``: the stiffness along each pass,
one row per track point (contract v2), with units and descriptions in the
Parquet field metadata and in ``docs/outputs.md``."""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from pipeline.io.atomic import atomic_path, atomic_write_text

from .columns import TRACK_TABLE
from .file_result import FileResult
from .tables import ABSOLUTE_AFTER_NS

_NAMES = tuple(c.name for c in TRACK_TABLE)


def track_columns(fr: FileResult) -> dict[str, list]:
    """The track points of one input's passes as columns (JSON-safe lists;
    NaN where empty)."""
    cols: dict[str, list] = {n: [] for n in _NAMES if n != "t_utc"}
    cols["t0_ns"] = int(fr.t0_ns)  # the file's: one value for its every point
    for p in fr.passes:
        tr = p.result.track
        if tr is None:
            continue
        n = tr.t_s.size
        cols["source"] += [fr.source] * n
        cols["pass"] += [int(p.result.pass_no)] * n
        for name in ("t_s", "k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m", "c1_ns_per_m",
                     "omega_rad_s", "k1_rel_std_pass", "k1_rel_std_shared"):
            v = getattr(tr, name)
            cols[name] += (np.full(n, np.nan) if v is None else np.asarray(v, float)).tolist()
        cols["evidence"] += [tr.evidence] * n
        cols["flag"] += [str(f) for f in tr.flag]
        cols["basis"] += [tr.basis] * n
    return cols


def _utc(t0_ns: np.ndarray, t_s: np.ndarray) -> pa.Array:
    us = np.round(t0_ns / 1e3 + t_s * 1e6)
    ok = (t0_ns >= ABSOLUTE_AFTER_NS) & np.isfinite(us)
    return pa.array(np.where(ok, us, 0).astype(np.int64), type=pa.timestamp("us", tz="UTC"),
                    mask=~ok)


def track_table(parts: Sequence[dict[str, list]]) -> pa.Table:
    """One Arrow table of the inputs' track columns, typed and described."""
    cat = {k: [v for p in parts for v in p.get(k, [])] for k in _NAMES if k != "t_utc"}
    cat["t0_ns"] = [p["t0_ns"] for p in parts if p.get("t_s") for _ in p["t_s"]]
    t_s = np.asarray(cat["t_s"], float)
    arrays = {}
    for c in TRACK_TABLE:
        if c.name == "t_utc":
            arrays[c.name] = _utc(np.asarray(cat["t0_ns"], np.int64), t_s)
        elif c.pandas == "str":
            arrays[c.name] = pa.array(cat[c.name], type=pa.string())
        elif c.pandas == "int64":
            arrays[c.name] = pa.array(cat[c.name], type=pa.int64())
        else:
            v = np.asarray(cat[c.name], float)
            arrays[c.name] = pa.array(v, type=pa.float64(), mask=~np.isfinite(v))
    fields = [pa.field(c.name, arrays[c.name].type, nullable=True,
                       metadata={"unit": c.unit, "description": c.description})
              for c in TRACK_TABLE]
    return pa.Table.from_arrays(list(arrays.values()), schema=pa.schema(fields))


def write_track_tables(out_dir: str | os.PathLike, parts: Sequence[dict[str, list]]) -> None:
    """Write ``k1_track.csv`` and ``k1_track.parquet`` into ``out_dir``, atomically
    (header only when no pass has a track)."""
    table = track_table(parts)
    # the CSV's time in ISO 8601 as passes.csv writes it (Arrow's own has a space)
    us = table.column("t_utc").cast(pa.int64()).to_numpy(zero_copy_only=False)
    text = np.char.add(np.datetime_as_string(us.astype("datetime64[us]"), unit="us"), "Z")
    utc = pa.array(text, mask=table.column("t_utc").is_null().to_numpy(zero_copy_only=False))
    csv_table = table.set_column(table.schema.get_field_index("t_utc"), "t_utc", utc)
    buf = io.BytesIO()
    pa_csv.write_csv(csv_table, buf, pa_csv.WriteOptions(quoting_style="needed"))
    atomic_write_text(os.path.join(os.fspath(out_dir), "k1_track.csv"),
                      buf.getvalue().decode())
    with atomic_path(os.path.join(os.fspath(out_dir), "k1_track.parquet")) as tmp:
        pq.write_table(table, tmp, compression="zstd")
