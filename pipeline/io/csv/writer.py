"""Write a :class:`~pipeline.recording.Recording` as the contract's CSV export.

``time_s,drum_accel_mps2,frame_front_accel_mps2,frame_rear_accel_mps2,vibrator_rpm[,pass][,phase_pulse]``
``[,m0r_kgm]`` (then ``latitude_deg,longitude_deg,gnss_quality`` when the recording has GNSS
fixes, each at the row nearest its time), one row per accelerometer sample,
plus ``<stem>.machine.toml`` beside it.

Choices (a DAQ export's conventions):

- an invalid accelerometer sample (NaN, dropped, truncated) is an empty field,
  as a DAQ export writes a missing value; a clipped sample keeps its rail value
  (the reader finds the clipping again);
- ``vibrator_rpm`` holds each pickup sample at the row nearest its time and is
  empty elsewhere, so the pickup time is quantized to half a sample period; an
  invalid (NaN) pickup sample is empty too, so it reads back as no sample;
- ``pass`` is written when the recording has pass markers: ``k`` on rows with
  ``start_k <= time_s < end_k``, 0 elsewhere;
- ``phase_pulse`` is written when the recording has phase pulses: 1 in the
  row nearest each pulse, 0 elsewhere, so a pulse is quantized to half a
  sample period (+-0.5 ms, about +-7.6 degrees at 42 Hz, at 1 kHz);
- ``m0r_kgm`` is written when the recording has the amplitude setting: each
  entry's moment on the first row at or after its time (so the setting is
  in force on that row), empty elsewhere; of entries falling on one row the
  last holds, and entries after the last row are not written;
- accelerometer values are written with the shortest text that reads back to
  the same float32, rpm with the shortest text of its float64.
"""

from __future__ import annotations

import os

import numpy as np

from ...recording import (
    ACCEL_CHANNELS,
    AMPLITUDE_COLUMN,
    CSV_COLUMNS,
    FLAG_DROPPED,
    FLAG_NAN,
    FLAG_TRUNCATED,
    PHASE_COLUMN,
    Channel,
    Recording,
)
from ..atomic import atomic_open
from ..gnss import GNSS_COLUMNS, gga_code
from ..machine_file import beside_log_path, write_machine_toml

HEADER = ("time_s", *(CSV_COLUMNS[c] for c in ACCEL_CHANNELS), "vibrator_rpm")
PASS_COLUMN = "pass"
_EMPTY_FLAGS = FLAG_NAN | FLAG_DROPPED | FLAG_TRUNCATED


def _time_decimals(t_start_s: float, rate_hz: float) -> int:
    """Fewest decimals (<= 9) that write every grid time exactly."""
    for d in range(10):
        scale = 10.0**d
        step, start = scale / rate_hz, t_start_s * scale
        if abs(step - round(step)) < 1e-6 and abs(start - round(start)) < 1e-6:
            return d
    return 9


def _pass_column(rec: Recording, times_s: np.ndarray) -> np.ndarray:
    col = np.zeros(times_s.size, dtype=np.int64)
    starts: dict[int, float] = {}
    ends: dict[int, float] = {}
    for m in rec.pass_markers:
        if m.event == "start":
            starts[m.pass_no] = min(m.t_s, starts.get(m.pass_no, np.inf))
        elif m.event == "end":
            ends[m.pass_no] = max(m.t_s, ends.get(m.pass_no, -np.inf))
    for p in sorted(starts):
        t_end = ends.get(p, np.inf)
        col[(times_s >= starts[p] - 1e-12) & (times_s < t_end - 1e-12)] = p
    return col


def _pulse_column(rec: Recording, t_start_s: float, rate_hz: float,
                  n_rows: int) -> np.ndarray | None:
    """1 in the row nearest each phase pulse, else 0; None without pulses."""
    if rec.phase_pulse_t_s is None:
        return None
    col = np.zeros(n_rows, dtype=np.int64)
    j = np.rint((np.asarray(rec.phase_pulse_t_s, dtype=float) - t_start_s) * rate_hz)
    j = j[(j >= 0) & (j < n_rows)].astype(np.int64)
    col[j] = 1
    return col


def _amplitude_column(rec: Recording, t_start_s: float, rate_hz: float,
                      n_rows: int) -> np.ndarray | None:
    """Each setting's moment (kg m) on the first row at or after its time, NaN
    elsewhere; None without the setting."""
    a = rec.amplitude
    if a is None:
        return None
    col = np.full(n_rows, np.nan)
    t = np.asarray(a.t_s, dtype=float)
    order = np.argsort(t, kind="stable")
    # the 1e-6 of a sample: a time on the grid stays on its own row
    j = np.maximum(np.ceil((t[order] - t_start_s) * rate_hz - 1e-6), 0).astype(np.int64)
    # of entries on one row (j is sorted) the last holds there
    last = (j < n_rows) & np.append(j[1:] != j[:-1], True)
    col[j[last]] = np.asarray(a.m0r_kgm, dtype=float)[order][last]
    return col


def write_csv(path: str | os.PathLike, recording: Recording, *, machine_file: bool = True,
              chunk_rows: int = 100_000) -> None:
    """Write ``recording`` as the contract's CSV export, atomically.

    Parameters
    ----------
    path : path-like
        Destination ``.csv``; its folder must exist.
    recording : Recording
        Accelerometer channels (all at one sample rate, on one time grid),
        speed pickup, pass markers, phase pulses, amplitude setting, GNSS
        fixes, machine.
    machine_file : bool
        Also write ``<stem>.machine.toml`` from ``recording.machine``.
    chunk_rows : int
        Rows formatted at a time (bounds memory).

    Raises
    ------
    ValueError
        No accelerometer channel, channels at different rates or off one
        common grid, or ``machine_file`` without a machine.
    """
    chans = [recording.channels[c] for c in ACCEL_CHANNELS if c in recording.channels]
    if not chans:
        raise ValueError(f"{recording.source}: no accelerometer channel to write")
    rate = _common_rate(recording, chans)
    if machine_file and recording.machine is None:
        raise ValueError(f"{recording.source}: machine_file=True but the recording has no machine")
    t_start = min(ch.t0_s for ch in chans)
    offsets = _grid_offsets(recording, chans, t_start, rate)
    n_rows = max(offsets[ch.name] + len(ch) for ch in chans)

    # Full-length text columns would cost memory: keep numeric columns, format per chunk.
    accel = _accel_columns(recording, offsets, n_rows)
    rpm = _rpm_column(recording, t_start, rate, n_rows)
    with_pass = bool(recording.pass_markers)
    pulse = _pulse_column(recording, t_start, rate, n_rows)
    amplitude = _amplitude_column(recording, t_start, rate, n_rows)
    decimals = _time_decimals(t_start, rate)
    gnss = _gnss_columns(recording, t_start, rate, n_rows)

    header = (list(HEADER) + ([PASS_COLUMN] if with_pass else [])
               + ([PHASE_COLUMN] if pulse is not None else [])
               + ([AMPLITUDE_COLUMN] if amplitude is not None else [])
               + (list(GNSS_COLUMNS) if gnss else []))
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for i0 in range(0, n_rows, int(chunk_rows)):
            i1 = min(n_rows, i0 + int(chunk_rows))
            times = t_start + np.arange(i0, i1) / rate
            cols = [np.char.mod(f"%.{decimals}f", times)]
            for name in ACCEL_CHANNELS:
                cols.append(_text(accel[name][i0:i1]))
            cols.append(_text(rpm[i0:i1]))
            if with_pass:
                cols.append(_pass_column(recording, times).astype(str))
            if pulse is not None:
                cols.append(pulse[i0:i1].astype(str))
            if amplitude is not None:
                cols.append(_text(amplitude[i0:i1]))
            cols.extend(c[i0:i1] for c in gnss)
            rows = zip(*(c.tolist() for c in cols), strict=True)
            fh.write("\n".join(",".join(r) for r in rows) + "\n")
    if machine_file:
        write_machine_toml(beside_log_path(path), recording.machine)


def _common_rate(rec: Recording, chans: list[Channel]) -> float:
    """The accelerometers' one sample rate (Hz).

    Raises
    ------
    ValueError
        Channels at different rates.
    """
    rate = float(chans[0].rate_hz)
    for ch in chans:
        if not np.isclose(ch.rate_hz, rate, rtol=1e-9, atol=0):
            raise ValueError(
                f"{rec.source}: the CSV export needs one sample rate; "
                f"{chans[0].name} is at {rate} Hz, {ch.name} at {ch.rate_hz} Hz")
    return rate


def _grid_offsets(rec: Recording, chans: list[Channel], t_start: float,
                  rate: float) -> dict[str, int]:
    """Each channel's first row on the common grid from ``t_start`` (s) at ``rate`` (Hz).

    Raises
    ------
    ValueError
        A channel that starts off the grid (by more than 1/1000 of a sample).
    """
    offsets = {}
    for ch in chans:
        off = (ch.t0_s - t_start) * rate
        if abs(off - round(off)) > 1e-3:
            raise ValueError(f"{rec.source}: {ch.name} starts off the common time grid "
                             f"({ch.t0_s} s vs {t_start} s at {rate} Hz)")
        offsets[ch.name] = round(off)
    return offsets


def _accel_columns(rec: Recording, offsets: dict[str, int], n_rows: int) -> dict[str, np.ndarray]:
    """Every accelerometer column (m/s^2, float32) on the grid; NaN where there is
    no sample, or an empty one."""
    accel = {}
    for name in ACCEL_CHANNELS:
        v = np.full(n_rows, np.nan, dtype=np.float32)
        if name in rec.channels:
            ch = rec.channels[name]
            vals = np.asarray(ch.values, dtype=np.float32).copy()
            vals[(np.asarray(ch.flags) & _EMPTY_FLAGS) != 0] = np.nan
            v[offsets[name]:offsets[name] + len(ch)] = vals
        accel[name] = v
    return accel


def _rpm_column(rec: Recording, t_start: float, rate: float, n_rows: int) -> np.ndarray:
    """The speed pickup's readings (rpm) on the nearest grid rows; NaN between them."""
    rpm = np.full(n_rows, np.nan)
    sp = rec.speed
    if sp is not None and sp.t_s.size:
        j = np.rint((np.asarray(sp.t_s) - t_start) * rate).astype(np.int64)
        inside = (j >= 0) & (j < n_rows)
        order = np.argsort(np.asarray(sp.t_s)[inside], kind="stable")
        rpm[j[inside][order]] = np.asarray(sp.rpm, dtype=float)[inside][order]
    return rpm


def _gnss_columns(rec: Recording, t_start: float, rate: float,
                  n_rows: int) -> list[np.ndarray]:
    """Text of ``latitude_deg``, ``longitude_deg``, ``gnss_quality``: each fix at
    the row nearest its time (GGA 4 fixed, 5 float, 0 lost with no position),
    empty elsewhere; none without fixes."""
    g = rec.gnss
    if g is None or not g.t_s.size:
        return []
    j = np.rint((np.asarray(g.t_s) - t_start) * rate).astype(np.int64)
    inside = (j >= 0) & (j < n_rows)
    lat, lon = np.full(n_rows, np.nan), np.full(n_rows, np.nan)
    q = np.full(n_rows, np.nan)
    lat[j[inside]] = g.latitude_deg[inside]
    lon[j[inside]] = g.longitude_deg[inside]
    q[j[inside]] = gga_code(g.horizontal_std_m, g.valid, g.latitude_deg)[inside]
    quality = np.where(np.isfinite(q), np.nan_to_num(q).astype(np.int64).astype(str), "")
    return [_text(lat), _text(lon), quality.astype(object)]


def _text(v: np.ndarray) -> np.ndarray:
    """Shortest round-trip text of each value; empty where not finite."""
    out = v.astype(str).astype(object)
    out[~np.isfinite(v)] = ""
    return out
