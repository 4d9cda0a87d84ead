"""k1_track.*: an input's points as numpy columns kept in a file until the end
of the run, and the CSV written a piece at a time, to the same bytes."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pytest

from pipeline.outputs.tables import track
from pipeline.outputs.tables.track import (
    load_track_columns,
    save_track_columns,
    track_columns,
    write_track_csv,
)
from pipeline.results.fit import StiffnessTrack


def _track(t0: float, n: int, flags: tuple[str, ...], evidence: str, basis: str,
           with_std: bool = True) -> StiffnessTrack:
    t = t0 + np.arange(n) * 0.1
    k1 = 2e7 * (1 + 0.1 * np.sin(t))
    flag = np.array([flags[i % len(flags)] for i in range(n)], dtype="<U7")
    k1[flag == "lifted"] = np.nan
    std = np.full(n, 0.01) if with_std else None
    return StiffnessTrack(t, k1, 0.95 * k1, 1.05 * k1, np.full(n, 5e4), np.full(n, 264.0),
                          evidence, flag, 0.28, std, std, basis)


@pytest.fixture()
def tracked(file_result):
    """The synthetic input with a track on each pass: different flags, evidence
    and basis, one without the interval's parts."""
    tracks = (_track(5.0, 41, ("good", "lifted", "weak"), "amplitude", "sweep"),
              _track(30.0, 17, ("invalid", "good"), "pulse", "file", with_std=False))
    passes = tuple(dataclasses.replace(p, result=dataclasses.replace(p.result, track=tr))
                   for p, tr in zip(file_result.passes, tracks, strict=True))
    return dataclasses.replace(file_result, passes=passes)


def _rows(table: pa.Table) -> list[dict]:
    return table.to_pylist()


def test_columns_are_arrays_with_text_as_a_few_codes(tracked):
    cols = track_columns(tracked)
    # no Python object per point: the columns of a 10-hour log stay tens of MB
    assert all(isinstance(v, np.ndarray) and v.dtype != object for v in cols.values())
    n = sum(p.result.track.t_s.size for p in tracked.passes)
    assert cols["t_s"].shape == cols["flag.codes"].shape == (n,)
    assert sorted(cols["flag.values"]) == ["good", "invalid", "lifted", "weak"]
    assert list(cols["source.values"]) == [tracked.source]


def test_table_is_the_points_as_the_passes_hold_them(tracked):
    rows = _rows(track.track_table([track_columns(tracked)]))
    want = [(p.result.pass_no, float(t), str(f), p.result.track.evidence, p.result.track.basis)
            for p in tracked.passes for t, f in zip(p.result.track.t_s, p.result.track.flag,
                                                    strict=True)]
    assert [(r["pass"], r["t_s"], r["flag"], r["evidence"], r["basis"]) for r in rows] == want
    assert {r["source"] for r in rows} == {tracked.source}
    # empty where the point has no value, or the pass no interval parts
    assert all(r["k1_n_per_m"] is None for r in rows if r["flag"] == "lifted")
    assert all(r["k1_rel_std_pass"] is None for r in rows if r["pass"] == 2)


def test_saved_columns_come_back_the_same(tmp_path, tracked):
    cols = track_columns(tracked)
    save_track_columns(tmp_path / "t.track.npz", cols)
    back = load_track_columns(tmp_path / "t.track.npz")
    assert back.keys() == cols.keys()
    for k in cols:
        np.testing.assert_array_equal(back[k], cols[k])
        assert back[k].dtype == cols[k].dtype
    assert track.track_table([back]).equals(track.track_table([cols]))


def test_inputs_without_points_add_no_rows(tracked, file_result):
    one = track.track_table([track_columns(tracked)])
    both = track.track_table([{}, track_columns(file_result), track_columns(tracked)])
    assert both.equals(one)
    assert track.track_table([]).num_rows == 0


@pytest.mark.parametrize("rows_per_piece", [1, 7, 1 << 16])
def test_csv_in_pieces_is_the_csv_of_the_whole_table(tracked, monkeypatch, rows_per_piece):
    table = track.track_table([track_columns(tracked), track_columns(tracked)])
    whole = io.BytesIO()
    pa_csv.write_csv(track._csv_piece(table), whole,
                     pa_csv.WriteOptions(quoting_style="needed"))
    monkeypatch.setattr(track, "CSV_ROWS", rows_per_piece)
    pieces = io.BytesIO()
    write_track_csv(pieces, table)
    assert pieces.getvalue() == whole.getvalue()


def test_csv_of_no_points_is_the_header(tmp_path):
    track.write_track_tables(tmp_path, [])
    header = (tmp_path / "k1_track.csv").read_text().splitlines()
    assert header == [",".join(f'"{c.name}"' for c in track.TRACK_TABLE)]
