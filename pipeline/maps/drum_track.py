"""The drum's track: antenna fixes to drum-centre positions and facing.

A single antenna gives the direction of travel, not which way the machine
faces. The facing is inferred from continuity:

- the fixes are put on a uniform time grid (gaps up to :data:`MAX_GAP_S`
  bridged linearly, longer ones split the track), and the velocity is their
  Savitzky-Golay derivative over about :data:`SMOOTH_S`;
- the roller moves where its speed exceeds :data:`MOVING_M_S`; each run of
  motion is a drive;
- the first drive is taken as forward (a warning says so); a drive that sets
  off against the direction the previous one ended in is a reversal at
  standstill, which keeps the facing; one that sets off along it keeps the
  sense of travel;
- the travel direction is that of the chord from :data:`CHORD_M` behind to
  :data:`CHORD_M` ahead along the drive's path (steady at low speed, where
  the velocity's direction is noise);
- the facing is the travel direction times the sense, held through standstills.

The drum centre lies ``antenna_forward_m`` ahead of and ``antenna_left_m`` left
of the antenna along the facing (left is the facing turned 90 degrees
anticlockwise seen from above).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

#: Longest gap in the good fixes bridged by interpolation (s).
MAX_GAP_S = 10.0
#: Half the chord along the path that gives a drive's heading (m).
CHORD_M = 1.0
#: Speed above which the roller is moving (m/s).
MOVING_M_S = 0.15
#: Time over which the velocity is smoothed (s).
SMOOTH_S = 1.0
#: Time at each end of a drive over which its direction is averaged (s).
END_S = 1.0
#: Shortest drive (s); shorter runs of motion are jitter at standstill.
MIN_DRIVE_S = 1.0


@dataclass(frozen=True)
class DrumTrack:
    """The drum centre on a uniform time grid, in the lot's projected CRS.

    Attributes
    ----------
    t_s : ndarray
        Times, seconds from the recording's time zero.
    antenna_e_m, antenna_n_m : ndarray
        Antenna easting and northing (m).
    drum_e_m, drum_n_m : ndarray
        Drum-centre easting and northing (m).
    facing_e, facing_n : ndarray
        Unit vector of the machine's forward axis.
    speed_m_s : ndarray
        Travel speed (m/s).
    drive : ndarray of int
        Index of the drive (run of motion), -1 at standstill.
    sense : ndarray of int8
        +1 driving forward, -1 in reverse, 0 at standstill.
    std_m : ndarray
        Horizontal 1-sigma of the nearest good fix (m; NaN unknown).
    piece : ndarray of int
        Index of the stretch of track between long gaps in the fixes.
    """

    t_s: np.ndarray
    antenna_e_m: np.ndarray
    antenna_n_m: np.ndarray
    drum_e_m: np.ndarray
    drum_n_m: np.ndarray
    facing_e: np.ndarray
    facing_n: np.ndarray
    speed_m_s: np.ndarray
    drive: np.ndarray
    sense: np.ndarray
    std_m: np.ndarray
    piece: np.ndarray


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _grid(t: np.ndarray, e: np.ndarray, n: np.ndarray, std: np.ndarray):
    """Uniform grid over each stretch between long gaps: (t, e, n, std, piece, dt)."""
    dt = float(np.clip(np.median(np.diff(t)), 0.02, 1.0))
    cuts = np.flatnonzero(np.diff(t) > MAX_GAP_S) + 1
    parts = []
    for k, (a, b) in enumerate(zip(np.r_[0, cuts], np.r_[cuts, t.size], strict=True)):
        tg = t[a] + dt * np.arange(int(np.floor((t[b - 1] - t[a]) / dt + 1e-9)) + 1)
        near = np.clip(np.searchsorted(t[a:b], tg), 0, b - a - 1) + a
        parts.append((tg, np.interp(tg, t[a:b], e[a:b]), np.interp(tg, t[a:b], n[a:b]),
                      std[near], np.full(tg.size, k)))
    return (*(np.concatenate([p[i] for p in parts]) for i in range(5)), dt)


def _velocity(e: np.ndarray, n: np.ndarray, piece: np.ndarray, dt: float):
    ve, vn = np.zeros_like(e), np.zeros_like(n)
    win = max(5, int(round(SMOOTH_S / dt)) | 1)
    for k in np.unique(piece):
        s = piece == k
        if s.sum() >= win:
            ve[s] = savgol_filter(e[s], win, 2, deriv=1, delta=dt)
            vn[s] = savgol_filter(n[s], win, 2, deriv=1, delta=dt)
        elif s.sum() >= 2:
            ve[s], vn[s] = np.gradient(e[s], dt), np.gradient(n[s], dt)
    return ve, vn


def _drives(speed: np.ndarray, piece: np.ndarray, dt: float) -> np.ndarray:
    """Drive index per sample (-1 at standstill); a drive never spans two pieces."""
    drive = np.full(speed.size, -1, dtype=np.int64)
    moving = speed > MOVING_M_S
    moving[1:] &= piece[1:] == piece[:-1]  # a piece boundary ends a drive
    k = 0
    for a, b in _runs(moving):
        if (b - a) * dt >= MIN_DRIVE_S:
            drive[a:b] = k
            k += 1
    return drive


def _senses(ue: np.ndarray, un: np.ndarray, drive: np.ndarray, dt: float) -> np.ndarray:
    """+1/-1 per drive by continuity; the first drive forward."""
    m = max(1, int(round(END_S / dt)))
    n_drives = int(drive.max()) + 1
    senses = np.ones(n_drives, dtype=np.int8)
    prev_end = None
    for k in range(n_drives):
        idx = np.flatnonzero(drive == k)
        start = np.array([ue[idx[:m]].mean(), un[idx[:m]].mean()])
        if prev_end is not None:
            same = float(start @ prev_end) >= 0.0
            senses[k] = senses[k - 1] if same else -senses[k - 1]
        prev_end = np.array([ue[idx[-m:]].mean(), un[idx[-m:]].mean()])
    return senses


def drum_track(t_s: np.ndarray, easting_m: np.ndarray, northing_m: np.ndarray,
               std_m: np.ndarray, antenna_forward_m: float, antenna_left_m: float
               ) -> tuple[DrumTrack | None, list[tuple[str, float | None]]]:
    """The drum centre's track from the good antenna fixes.

    Parameters
    ----------
    t_s, easting_m, northing_m, std_m : ndarray
        Good fixes only (time order), projected (m), and their horizontal 1-sigma (m).
    antenna_forward_m, antenna_left_m : float
        The drum centre ahead of and left of the antenna (m).

    Returns
    -------
    track : DrumTrack or None
        None when the fixes never show the roller moving.
    notes : list of (str, float or None)
        Warnings with their times (s).
    """
    notes: list[tuple[str, float | None]] = []
    if t_s.size < 3:
        return None, [("fewer than 3 good GNSS fixes: no map", None)]
    t, e, n, std, piece, dt = _grid(t_s, easting_m, northing_m, std_m)
    ve, vn = _velocity(e, n, piece, dt)
    speed = np.hypot(ve, vn)
    drive = _drives(speed, piece, dt)
    if drive.max() < 0:
        return None, [("the GNSS fixes never show the roller moving: no map", None)]
    ue, un = _chord_directions(e, n, drive)
    senses = _senses(ue, un, drive, dt)
    first = float(t[np.argmax(drive >= 0)])
    notes.append(("facing of the machine unknown at the first drive: its first motion is "
                  "taken as forward, later ones follow by continuity (a reversal at "
                  "standstill keeps the facing)", first))
    sense = np.where(drive >= 0, senses[np.maximum(drive, 0)], 0).astype(np.int8)
    fe = np.where(drive >= 0, sense * ue, np.nan)
    fn = np.where(drive >= 0, sense * un, np.nan)
    fe, fn = _hold(fe), _hold(fn)
    drum_e = e + antenna_forward_m * fe - antenna_left_m * fn
    drum_n = n + antenna_forward_m * fn + antenna_left_m * fe
    return DrumTrack(t, e, n, drum_e, drum_n, fe, fn, speed, drive, sense, std,
                     piece), notes


def _chord_directions(e: np.ndarray, n: np.ndarray,
                      drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit travel direction per sample of each drive: the chord over
    ``+-CHORD_M`` of path (clipped at the drive's ends); 0 at standstill."""
    ue, un = np.zeros_like(e), np.zeros_like(n)
    for k in range(int(drive.max()) + 1):
        idx = np.flatnonzero(drive == k)
        s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(e[idx]), np.diff(n[idx])))))
        half = min(CHORD_M, 0.5 * s[-1])
        back = idx[np.searchsorted(s, np.clip(s - half, 0, s[-1]), side="left")]
        ahead = idx[np.minimum(np.searchsorted(s, np.clip(s + half, 0, s[-1]), side="left"),
                               idx.size - 1)]
        de, dn = e[ahead] - e[back], n[ahead] - n[back]
        norm = np.hypot(de, dn)
        norm[norm == 0] = 1.0
        ue[idx], un[idx] = de / norm, dn / norm
    return ue, un


def _hold(v: np.ndarray) -> np.ndarray:
    """NaN filled with the last value before (the first value before any)."""
    ok = np.isfinite(v)
    idx = np.where(ok, np.arange(v.size), 0)
    np.maximum.accumulate(idx, out=idx)
    out = v[idx]
    first = np.argmax(ok)
    out[:first] = v[first]
    return out
