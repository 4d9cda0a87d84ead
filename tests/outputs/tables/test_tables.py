"""passes.csv / passes.parquet: contract column order, empty k1, stable bytes."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pyarrow.parquet as pq

from pipeline.outputs.tables.passes import columns_of, csv_text, pass_row, write_tables
from pipeline.results.fit import CONTRACT_COLUMNS


def _rows(fr):
    return [pass_row(p.result) for p in fr.passes]


def test_columns_contract_first_then_extras_in_order(tmp_path, file_result):
    rows = _rows(file_result)
    rows[1]["late_extra"] = "x"
    cols = columns_of(rows)
    assert tuple(cols[: len(CONTRACT_COLUMNS)]) == CONTRACT_COLUMNS
    assert cols[len(CONTRACT_COLUMNS):] == ["cmv_steady", "advice", "late_extra"]
    write_tables(tmp_path, rows)
    with open(tmp_path / "passes.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == cols
    assert pq.read_table(tmp_path / "passes.parquet").column_names == cols


def test_empty_k1_is_empty_field_and_null(tmp_path, file_result):
    rows = _rows(file_result)
    write_tables(tmp_path, rows)
    with open(tmp_path / "passes.csv", newline="") as fh:
        recs = list(csv.DictReader(fh))
    assert recs[0]["status"] == "ok" and float(recs[0]["k1_n_per_m"]) == 2.0e7
    assert recs[1]["status"] == "not_identifiable"
    assert recs[1]["k1_n_per_m"] == "" and recs[1]["k1_low_n_per_m"] == ""
    t = pq.read_table(tmp_path / "passes.parquet").to_pydict()
    assert t["k1_n_per_m"] == [2.0e7, None]
    assert t["pass"] == [1, 2] and t["source"] == ["synthetic.mcap"] * 2
    # parquet keeps full precision; the CSV has 10 significant digits
    wn3 = rows[0]["omega_n3_rad_s"]
    assert t["omega_n3_rad_s"][0] == wn3
    assert math.isclose(float(recs[0]["omega_n3_rad_s"]), wn3, rel_tol=1e-9)


def test_rewrite_is_byte_identical_and_survives_json_round_trip(tmp_path, file_result):
    rows = _rows(file_result)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    write_tables(a, rows)
    # rows as a resumed run reads them back from its record (NaN kept)
    plain = [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()}
             for r in rows]
    back = json.loads(json.dumps(plain))
    write_tables(b, back)
    for name in ("passes.csv", "passes.parquet"):
        assert (a / name).read_bytes() == (b / name).read_bytes()


def test_no_rows_gives_header_only():
    text = csv_text([])
    assert text.strip().split(",") == list(CONTRACT_COLUMNS)
