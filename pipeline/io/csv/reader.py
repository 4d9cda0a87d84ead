"""Read a CSV export into a :class:`~pipeline.recording.Recording`.

``time_s,drum_accel_mps2,frame_front_accel_mps2,frame_rear_accel_mps2,vibrator_rpm[,pass]``
``[,phase_pulse][,m0r_kgm]``

Other exports (another delimiter, decimal commas, a preamble, units in
brackets, other column names, ISO times) are laid out by
:mod:`pipeline.io.csv.layout` from the sniffed dialect and the input mapping;
what was assumed goes into the processing record.

- Read in chunks (pandas, C engine), so memory holds only the numeric arrays.
- A UTF-8 byte-order mark and Windows line ends are accepted. A last row
  without a line break was cut short and is dropped, with a warning.
- Time zero is the first row: ``t0_ns = round(time_s[0] * 1e9)`` counted from
  an unknown epoch (the export carries no absolute time; ISO times in messages
  therefore read as 1970), so every ``*_s`` time is ``time_s - time_s[0]``.
- The sample rate is fitted to the ``time_s`` column (uniform sampling); rows
  are placed on that grid, so rows out of order are put back in place, missing
  rows become dropped samples and repeated rows are dropped, each with a warning.
- An empty accelerometer field (or text that is not a number) is an invalid
  sample, masked ``FLAG_NAN``; runs at the rail are masked ``FLAG_CLIPPED``.
- ``vibrator_rpm`` blanks are gaps between pickup samples, not zeros.
- ``pass`` (optional): changes of the pass number become start/end markers.
- ``phase_pulse`` (optional, v2): each row that is 1 after a 0 is a phase
  pulse at that row's time (:mod:`pipeline.io.pulses`), good to one sample.
- ``m0r_kgm`` (optional, v3): the eccentric moment of the amplitude setting
  in force, given where it changed and empty elsewhere; each row with a value
  is an entry of ``recording.amplitude`` (:mod:`pipeline.io.amplitude`), a
  moment not > 0 is left out with a warning.
- ``latitude_deg``, ``longitude_deg``, ``gnss_quality`` (optional, v2): GNSS
  fixes where a row has them (:mod:`pipeline.io.gnss`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ...errors import InputError
from ...model.machine import MachineError
from ...recording import (
    ACCEL_CHANNELS,
    AMPLITUDE_COLUMN,
    CSV_COLUMNS,
    FLAG_CLIPPED,
    FLAG_DROPPED,
    FLAG_NAN,
    Channel,
    PassMarker,
    Recording,
    SpeedSeries,
)
from ..amplitude import checked_amplitude
from ..assemble import clip_runs
from ..gnss import GNSS_COLUMNS, csv_series
from ..grid import MAX_GRID_FACTOR, GridError, first_of_each, fit_grid
from ..input_map import InputMap
from ..limits import mask_absurd
from ..machine_file import resolve_machine
from ..pulses import checked_pulses, pulses_from_column
from .layout import (  # noqa: F401 (NAME, SUFFIXES, detect: this format's, with read)
    NAME,
    PASS_COLUMN,
    PHASE_COLUMN,
    RPM_COLUMN,
    SUFFIXES,
    TIME_COLUMN,
    Layout,
    detect,
    resolve_layout,
)

CHUNK_ROWS = 200_000


def _numeric(chunk: pd.DataFrame, column: str, bad: dict[str, list],
             decimal: str = ".") -> np.ndarray:
    """Column as float64; text that is not a number becomes NaN and is counted."""
    raw = chunk[column]
    if decimal != ".":
        raw = raw.str.replace(decimal, ".", regex=False)
    num = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
    text = raw.notna().to_numpy() & (raw.astype("string").str.strip() != "").to_numpy()
    wrong = text & np.isnan(num)
    # "nan"/"NaN" is how some exports write a missing value: not text in a number column.
    wrong &= ~raw.astype("string").str.strip().str.lower().isin(["nan", "na", "n/a"]).to_numpy()
    if wrong.any():
        entry = bad.setdefault(column, [0, None, None])
        entry[0] += int(wrong.sum())
        if entry[1] is None:
            i = int(np.argmax(wrong))
            entry[1] = int(chunk.index[i])
            entry[2] = str(raw.iloc[i])
    return num


def _iso_seconds(chunk: pd.DataFrame, column: str, bad: dict[str, list]) -> np.ndarray:
    """ISO 8601 times as seconds since the UNIX epoch (NaN where not a time)."""
    raw = chunk[column]
    ts = pd.to_datetime(raw, utc=True, format="ISO8601", errors="coerce")
    ns = ts.dt.tz_convert(None).to_numpy(dtype="datetime64[ns]").astype(np.int64)
    out = np.where(ts.isna().to_numpy(), np.nan, ns / 1e9)
    wrong = np.isnan(out) & raw.notna().to_numpy()
    if wrong.any():
        entry = bad.setdefault(column, [0, None, None])
        entry[0] += int(wrong.sum())
        if entry[1] is None:
            i = int(np.argmax(wrong))
            entry[1], entry[2] = int(chunk.index[i]), str(raw.iloc[i])
    return out


def _read_columns(path: Path, source: str, layout: Layout) -> tuple[dict, dict]:
    sn = layout.sniffed
    by_header = {sn.raw_name(h): c for c, h in layout.columns.items()}
    wanted = list(layout.columns)
    parts: dict[str, list[np.ndarray]] = {c: [] for c in wanted}
    bad: dict[str, list] = {}
    try:
        # index_col=False: rows with more fields than the header must not turn
        # their leading fields into a (tuple) row index.
        reader = pd.read_csv(path, usecols=lambda h: h.strip().strip('"').strip() in by_header,
                             dtype=str, keep_default_na=False, sep=sn.delimiter,
                             skiprows=sn.skiprows(), na_values=[""], chunksize=CHUNK_ROWS,
                             encoding="utf-8-sig", skipinitialspace=True, index_col=False)
        for chunk in reader:
            chunk.columns = [by_header[c.strip().strip('"').strip()] for c in chunk.columns]
            for c in wanted:
                if c == TIME_COLUMN and layout.iso_time:
                    parts[c].append(_iso_seconds(chunk, c, bad))
                    continue
                num = _numeric(chunk, c, bad, sn.decimal)
                factor, offset = layout.scale.get(c, (1.0, 0.0))
                if factor != 1.0 or offset != 0.0:
                    num = num * factor - offset
                # Samples and pass numbers fit float32 exactly: half the memory.
                keep64 = c in (TIME_COLUMN, RPM_COLUMN, AMPLITUDE_COLUMN, *GNSS_COLUMNS)
                parts[c].append(num if keep64 else num.astype(np.float32))
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as err:
        raise InputError(source, f"not a readable CSV export: {err}") from None
    out = {c: (np.concatenate(v) if v else np.zeros(0)) for c, v in parts.items()}
    return out, bad


def _unterminated(path: Path) -> bool:
    """True when the file's last byte is not a line break."""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            if fh.tell() == 0:
                return False
            fh.seek(-1, os.SEEK_END)
            return fh.read(1) not in (b"\n", b"\r")
    except OSError:
        return False


def _grid(t: np.ndarray, source: str, time_name: str = TIME_COLUMN) -> tuple[np.ndarray, float]:
    """Grid index of each row and the fitted sample rate (Hz)."""
    try:
        return fit_grid(t, time_name, "export")
    except GridError as err:
        raise InputError(source, str(err), time_name, err.t_s) from None


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_map: InputMap | None = None) -> Recording:
    """Read one CSV export: the contract's, or another dialect (sniffed or mapped).

    Parameters
    ----------
    path : path-like
        The ``.csv`` file.
    machine_file : path-like, optional
        ``--machine FILE``; otherwise ``<stem>.machine.toml`` beside the file.
    input_map : InputMap, optional
        Column names, units and dialect (:mod:`pipeline.io.input_map`); what
        it leaves out is sniffed and recorded in ``recording.processing``.

    Returns
    -------
    Recording

    Raises
    ------
    InputError
        No header row, no time or no accelerometer column (the message
        names the header, the delimiter guessed and the closest match), a
        broken time column, an unreadable file, or no machine parameters.
    """
    p = Path(path)
    source = p.name
    try:
        p.stat()
    except OSError as err:
        raise InputError(source, f"cannot read file: {err.strerror or err}") from None
    layout = resolve_layout(p, source, input_map)
    sha = _sha256(p, source)
    data, bad = _read_columns(p, source, layout)
    # An export ends its rows with line breaks: a last row without one was cut
    # short (power loss) and may hold a number cut to fewer digits.
    t_cut = None
    if data[TIME_COLUMN].size and _unterminated(p):
        t_cut = float(data[TIME_COLUMN][-1])
        data = {c: v[:-1] for c, v in data.items()}

    t = data[TIME_COLUMN]
    good_t = np.isfinite(t)
    if not good_t.any():
        raise InputError(source, "no row with a valid time_s", TIME_COLUMN)
    t_first = float(np.min(t[good_t]))
    rec = Recording(source=source, path=str(p), sha256=sha, format=NAME,
                    t0_ns=round(t_first * 1e9), machine=None, machine_source="",
                    channels={}, speed=None)
    rec.record(f"read {source} ({t.size} rows) with pipeline.io.csv.reader")
    if input_map is not None:
        rec.record(f"input mapping from {input_map.source}")
    if layout.notes:
        rec.record("CSV layout: " + "; ".join(layout.notes))
    _warn_cut_and_bad(rec, t_cut, bad, t, t_first)
    if not good_t.all():
        _warn_untimed(rec, good_t, t, t_first)
        data = {c: v[good_t] for c, v in data.items()}
    _fill(rec, data, layout, data[TIME_COLUMN] - t_first)
    try:
        rec.machine, rec.machine_source = resolve_machine(p, machine_file, None)
    except MachineError as err:
        raise InputError(source, f"machine parameters: {err}") from None
    rec.record(f"machine from {rec.machine_source}")
    mask_absurd(rec)
    return rec


def _sha256(p: Path, source: str) -> str:
    try:
        with open(p, "rb") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()
    except OSError as err:
        raise InputError(source, f"cannot read file: {err.strerror or err}") from None


def _warn_cut_and_bad(rec: Recording, t_cut: float | None, bad: dict, t: np.ndarray,
                      t_first: float) -> None:
    """Warnings for a last row cut short and for fields that are not numbers."""
    if t_cut is not None:
        timed = np.isfinite(t_cut)
        rec.warn("last row has no line break (file cut short?): dropped"
                 + ("" if timed else f" (t unknown: its time_s is not a number; data row "
                    f"{t.size + 1})"), TIME_COLUMN, t_cut - t_first if timed else None)
    for column, (count, row, text) in bad.items():
        t_row = float(t[row] - t_first) if row < t.size and np.isfinite(t[row]) else None
        rec.warn(f"{count} field(s) not a number (first at data row {row + 1}: {text!r}"
                 f"{'' if t_row is not None else '; t unknown: its time_s is not a number'}); "
                 "masked as invalid", column, t_row)


def _warn_untimed(rec: Recording, good_t: np.ndarray, t: np.ndarray, t_first: float) -> None:
    """The rows without a valid time, which are dropped: how many and where."""
    first_bad = int(np.argmin(good_t))
    before = np.flatnonzero(good_t[:first_bad])
    t_near = float(t[before[-1]] - t_first) if before.size else None
    where = (f"first at data row {first_bad + 1}, after the row at this time"
             if t_near is not None else
             f"t unknown: first at data row {first_bad + 1}, before any timed row")
    rec.warn(f"{int((~good_t).sum())} row(s) without a valid time_s dropped ({where})",
             TIME_COLUMN, t_near)


def _fill(rec: Recording, data: dict, layout, t_rel: np.ndarray) -> None:
    """The channels on their uniform grid, the speed, markers, phase pulses,
    position and amplitude setting of the timed rows (``t_rel``: their times
    from the first, s)."""
    t = data[TIME_COLUMN]
    idx, rate = _grid(t, rec.source)
    rows, at, n_grid = _place_rows(t, t_rel, idx, rate, rec)
    for name in ACCEL_CHANNELS:
        column = CSV_COLUMNS[name]
        if column not in data:
            rec.warn(f"missing channel: no {column!r} column (the whole export, from its "
                     "start)", name, 0.0)
            continue
        rec.channels[name] = _accel_channel(name, data[column], rows, at, n_grid, rate, rec)
    rec.speed = _speed(data, t_rel, rec)
    rec.pass_markers = _markers(data, t_rel, rec)
    if PHASE_COLUMN in data:
        order = np.argsort(t_rel, kind="stable")
        column = layout.columns[PHASE_COLUMN]
        raw = pulses_from_column(t_rel[order], data[PHASE_COLUMN][order], rec, column)
        rec.phase_pulse_t_s = checked_pulses(raw, rec, column, rec.t_end_s)
    rec.gnss = csv_series(data, t_rel, rec)
    if AMPLITUDE_COLUMN in data:
        given = ~np.isnan(data[AMPLITUDE_COLUMN])  # empty: the setting unchanged
        rec.amplitude = checked_amplitude(t_rel[given], data[AMPLITUDE_COLUMN][given], rec,
                                          layout.columns[AMPLITUDE_COLUMN])
    rec.record(f"uniform grid {rate:g} Hz, {n_grid} samples")


def _place_rows(t: np.ndarray, t_rel: np.ndarray, idx: np.ndarray, rate: float,
                rec: Recording) -> tuple[np.ndarray, np.ndarray, int]:
    """Rows kept, their grid indices and the grid length; problems reported."""
    n_grid = int(idx.max()) + 1
    if n_grid > MAX_GRID_FACTOR * t.size + 1000:
        ts = np.sort(t_rel)
        jump = int(np.argmax(np.diff(ts)))
        raise InputError(rec.source, f"time_s jumps by {np.diff(ts)[jump]:.6g} s: not a "
                         f"uniformly sampled export at {rate:g} Hz", TIME_COLUMN,
                         float(ts[jump]))
    back = np.diff(t) < 0
    if back.any():
        rec.warn(f"{int(back.sum())} row(s) out of time order; placed by time_s",
                 TIME_COLUMN, float(t_rel[1:][back][0]))
    off_grid = np.abs(t_rel - idx / rate) > 0.25 / rate
    if off_grid.any():
        rec.warn(f"{int(off_grid.sum())} row(s) more than a quarter sample off the "
                 f"{rate:g} Hz grid; placed at the nearest sample", TIME_COLUMN,
                 float(t_rel[off_grid][0]))
    # First row wins where two rows land on one sample.
    uniq = first_of_each(idx)
    if not uniq.all():
        rec.warn(f"{int((~uniq).sum())} repeated row(s) (same sample time) dropped",
                 TIME_COLUMN, float(t_rel[~uniq][0]))
    rows, at = np.flatnonzero(uniq), idx[uniq]
    missing = n_grid - at.size
    if missing:
        held = np.zeros(n_grid, dtype=bool)
        held[at] = True
        rec.warn(f"{missing} missing row(s) (gaps in time_s); samples marked dropped",
                 TIME_COLUMN, float(np.argmin(held) / rate))
    return rows, at, n_grid


def _accel_channel(name: str, column: np.ndarray, rows: np.ndarray, at: np.ndarray,
                   n_grid: int, rate: float, rec: Recording) -> Channel:
    values = np.full(n_grid, np.nan, dtype=np.float32)
    flags = np.full(n_grid, FLAG_DROPPED, dtype=np.uint8)
    values[at] = column[rows]
    flags[at] = 0
    # infinite values are absurd ones, masked and named by .limits
    nan = (flags == 0) & np.isnan(values)
    flags[nan] |= FLAG_NAN
    values[nan] = np.nan
    if nan.any():
        rec.warn(f"{int(nan.sum())} empty or invalid sample(s) masked", name,
                 float(np.argmax(nan) / rate))
    clip = clip_runs(values, flags)
    for s, e in clip:
        flags[s:e] |= FLAG_CLIPPED
    if clip:
        rec.warn(f"{sum(e - s for s, e in clip)} sample(s) clipped at the rail masked", name,
                 float(clip[0][0] / rate))
    return Channel(name, 0.0, rate, values, flags)


def _speed(data: dict, t_rel: np.ndarray, rec: Recording) -> SpeedSeries | None:
    if RPM_COLUMN not in data:
        rec.warn(f"missing channel: no {RPM_COLUMN!r} column (the whole export, from its "
                 "start)", RPM_COLUMN, 0.0)
        return None
    rpm = data[RPM_COLUMN]
    # A blank is "no new pickup sample", not a zero. Text cells were warned about
    # above and are left out like blanks.
    present = ~np.isnan(rpm)
    order = np.argsort(t_rel[present], kind="stable")
    return SpeedSeries(t_rel[present][order], rpm[present][order])


def _markers(data: dict, t_rel: np.ndarray, rec: Recording) -> list[PassMarker]:
    if PASS_COLUMN not in data:
        return []
    order = np.argsort(t_rel, kind="stable")
    t = t_rel[order]
    raw = data[PASS_COLUMN][order]
    bad = ~np.isfinite(raw) | (raw < 0) | (raw != np.round(raw))
    if bad.any():
        rec.warn(f"{int(bad.sum())} invalid pass value(s) (empty, negative or not whole); "
                 "the previous row's pass used", PASS_COLUMN, float(t[bad][0]))
        s = pd.Series(np.where(bad, np.nan, raw)).ffill().fillna(0.0)
        raw = s.to_numpy()
    p = raw.astype(np.int64)
    out: list[PassMarker] = []
    prev = np.concatenate(([0], p[:-1]))
    for i in np.flatnonzero(p != prev):
        if prev[i] > 0:
            out.append(PassMarker(float(t[i]), int(prev[i]), "end"))
        if p[i] > 0:
            out.append(PassMarker(float(t[i]), int(p[i]), "start"))
    return out
