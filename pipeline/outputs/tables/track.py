"""``k1_track.parquet`` and ``k1_track.csv``: the stiffness along each pass,
one row per track point (contract v2), with units and descriptions in the
Parquet field metadata and in ``docs/outputs.md``.

An input's points are kept as numpy columns (:func:`track_columns`), its text
columns as codes into their few distinct values: a 10-hour log has about
800 000 points, which as Python objects would take hundreds of MB. They wait
for the end of the run in a file beside the input's resume record
(:func:`save_track_columns`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from pipeline.io.atomic import atomic_open, atomic_path

from ...results.file import FileResult
from .columns import TRACK_TABLE
from .passes import ABSOLUTE_AFTER_NS

#: Text columns, kept as ``NAME.codes`` (int32 per point) into ``NAME.values``.
TEXT_COLUMNS = tuple(c.name for c in TRACK_TABLE if c.pandas == "str")
#: Number columns taken from each pass's :class:`~pipeline.results.fit.StiffnessTrack`.
FLOAT_COLUMNS = tuple(c.name for c in TRACK_TABLE
                      if c.pandas not in ("str", "int64") and c.name != "t_utc")
#: Rows per piece of ``k1_track.csv``: its time text is made a piece at a time.
CSV_ROWS = 1 << 16

TrackColumns = Mapping[str, np.ndarray]


def _coded(values: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-pass text arrays as one array of codes into their distinct values
    (in order of first appearance)."""
    vocab: dict[str, int] = {}
    codes = []
    for v in values:
        distinct, inverse = np.unique(np.asarray(v, dtype=str), return_inverse=True)
        lut = np.array([vocab.setdefault(str(x), len(vocab)) for x in distinct], dtype=np.int32)
        codes.append(lut[inverse.ravel()])
    joined = np.concatenate(codes) if codes else np.zeros(0, np.int32)
    return joined, np.array(list(vocab), dtype=str)


def track_columns(fr: FileResult) -> dict[str, np.ndarray]:
    """The track points of one input's passes as numpy columns (NaN where empty).

    Returns
    -------
    dict
        ``t0_ns`` (the file's, one value for its every point), ``pass`` (int64),
        the number columns (float64), and for each text column its
        ``NAME.codes`` and ``NAME.values``.
    """
    tracks = [(int(p.result.pass_no), p.result.track) for p in fr.passes
              if p.result.track is not None]
    n = np.array([tr.t_s.size for _, tr in tracks], dtype=np.int64)
    cols = {"t0_ns": np.array(int(fr.t0_ns), dtype=np.int64),
            "pass": np.repeat(np.array([k for k, _ in tracks], dtype=np.int64), n)}
    for name in FLOAT_COLUMNS:
        parts = [np.full(tr.t_s.size, np.nan) if getattr(tr, name) is None
                 else np.asarray(getattr(tr, name), float) for _, tr in tracks]
        cols[name] = np.concatenate(parts) if parts else np.zeros(0)
    per_pass = {"source": lambda tr: fr.source, "evidence": lambda tr: tr.evidence,
                "basis": lambda tr: tr.basis}
    for name in TEXT_COLUMNS:
        if name == "flag":
            cols["flag.codes"], cols["flag.values"] = _coded([tr.flag for _, tr in tracks])
            continue
        codes, values = _coded([[per_pass[name](tr)] for _, tr in tracks])
        cols[f"{name}.codes"], cols[f"{name}.values"] = np.repeat(codes, n), values
    return cols


def save_track_columns(path: str | os.PathLike, cols: TrackColumns) -> None:
    """Write :func:`track_columns` to ``path`` (``.npz``, no pickles), atomically."""
    with atomic_open(path, "wb") as fh:
        np.savez(fh, **cols)


def load_track_columns(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The columns :func:`save_track_columns` wrote."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _utc(t0_ns: np.ndarray, t_s: np.ndarray) -> pa.Array:
    us = np.round(t0_ns / 1e3 + t_s * 1e6)
    ok = (t0_ns >= ABSOLUTE_AFTER_NS) & np.isfinite(us)
    return pa.array(np.where(ok, us, 0).astype(np.int64), type=pa.timestamp("us", tz="UTC"),
                    mask=~ok)


def _text(parts: Sequence[TrackColumns], name: str) -> pa.Array:
    """A text column of every input, its codes decoded."""
    pieces = [pa.array(p[f"{name}.values"], type=pa.string()).take(pa.array(p[f"{name}.codes"]))
              for p in parts]
    return pa.concat_arrays(pieces) if pieces else pa.array([], type=pa.string())


def track_table(parts: Sequence[TrackColumns]) -> pa.Table:
    """One Arrow table of the inputs' track columns, typed and described
    (an empty mapping: an input without points)."""
    parts = [p for p in parts if p and "t_s" in p]

    def joined(name: str, dtype) -> np.ndarray:
        return np.concatenate([np.asarray(p[name], dtype) for p in parts] or [np.zeros(0, dtype)])

    t_s = joined("t_s", float)
    t0 = np.repeat(np.array([int(p["t0_ns"]) for p in parts], dtype=np.int64),
                   [np.asarray(p["t_s"]).size for p in parts])
    arrays = {}
    for c in TRACK_TABLE:
        if c.name == "t_utc":
            arrays[c.name] = _utc(t0, t_s)
        elif c.pandas == "str":
            arrays[c.name] = _text(parts, c.name)
        elif c.pandas == "int64":
            arrays[c.name] = pa.array(joined(c.name, np.int64), type=pa.int64())
        else:
            v = t_s if c.name == "t_s" else joined(c.name, float)
            arrays[c.name] = pa.array(v, type=pa.float64(), mask=~np.isfinite(v))
    fields = [pa.field(c.name, arrays[c.name].type, nullable=True,
                       metadata={"unit": c.unit, "description": c.description})
              for c in TRACK_TABLE]
    return pa.Table.from_arrays(list(arrays.values()), schema=pa.schema(fields))


def _csv_piece(table: pa.Table) -> pa.Table:
    """Rows of the track table with the time in ISO 8601 as passes.csv writes it
    (Arrow's own text has a space)."""
    us = table.column("t_utc").cast(pa.int64()).to_numpy(zero_copy_only=False)
    text = np.char.add(np.datetime_as_string(us.astype("datetime64[us]"), unit="us"), "Z")
    utc = pa.array(text, type=pa.string(),
                   mask=table.column("t_utc").is_null().to_numpy(zero_copy_only=False))
    return table.set_column(table.schema.get_field_index("t_utc"), "t_utc", utc)


def write_track_csv(fh, table: pa.Table) -> None:
    """The table as CSV into the binary file ``fh``, :data:`CSV_ROWS` rows at a
    time (the bytes of one ``write_csv`` of the whole table)."""
    head = _csv_piece(table.slice(0, 0))
    with pa_csv.CSVWriter(fh, head.schema,
                          write_options=pa_csv.WriteOptions(quoting_style="needed")) as w:
        w.write_table(head)
        for i in range(0, table.num_rows, CSV_ROWS):
            w.write_table(_csv_piece(table.slice(i, CSV_ROWS)))


def write_track_tables(out_dir: str | os.PathLike, parts: Sequence[TrackColumns]) -> None:
    """Write ``k1_track.csv`` and ``k1_track.parquet`` into ``out_dir``, atomically
    (header only when no pass has a track)."""
    table = track_table(parts)
    with atomic_open(os.path.join(os.fspath(out_dir), "k1_track.csv"), "wb") as fh:
        write_track_csv(fh, table)
    with atomic_path(os.path.join(os.fspath(out_dir), "k1_track.parquet")) as tmp:
        pq.write_table(table, tmp, compression="zstd")
