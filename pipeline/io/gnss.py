"""GNSS fixes of the antenna: the ``/gnss/fix`` topic and the CSV columns.

MCAP: Foxglove's ``foxglove.LocationFix`` in JSON or protobuf, decoded with the
file's schema. It carries no fix type: a fix's quality is judged from
``position_covariance`` (its horizontal 1-sigma, the larger of the East and
North standard deviations). CSV: ``latitude_deg``, ``longitude_deg`` and
``gnss_quality`` (NMEA GGA codes), empty where no new fix.

A lost fix (no position, or an absurd one) and a float fix (RTK float, or a
horizontal 1-sigma above :data:`FIXED_STD_M`) are kept in the series with
``valid`` False and named in a warning with their times; the good fixes are
never dropped. A gap in the fixes longer than :data:`GAP_INTERVALS` median
fix intervals (a logger writes nothing while it has no fix) is named too.
"""

from __future__ import annotations

from array import array
from typing import Any

import numpy as np

from ..recording import GnssSeries, Recording

GNSS_TOPIC = "/gnss/fix"
LOCATION_FIX = "foxglove.LocationFix"
#: CSV columns of contract v2.
LATITUDE_COLUMN, LONGITUDE_COLUMN, QUALITY_COLUMN = "latitude_deg", "longitude_deg", "gnss_quality"
GNSS_COLUMNS = (LATITUDE_COLUMN, LONGITUDE_COLUMN, QUALITY_COLUMN)
#: Horizontal 1-sigma (m) above which a fix is not an RTK fixed one (masked).
FIXED_STD_M = 0.10
#: No fix for this many median fix intervals is a loss of fix, named in a warning.
GAP_INTERVALS = 3.0
#: Fixes timed this far outside the log's data (s) are not believed.
STRAY_S = 60.0
#: NMEA GGA fix quality codes.
GGA_NAMES = {0: "invalid", 1: "GPS", 2: "DGPS", 3: "PPS", 4: "RTK fixed", 5: "RTK float",
             6: "estimated (dead reckoning)", 7: "manual input", 8: "simulation"}
GGA_GOOD = (4,)
GGA_COARSE = (1, 2)
#: Nominal horizontal 1-sigma (m) of a GGA code, for the map's weighting only.
GGA_STD_M = {4: 0.02, 5: 0.3, 2: 0.5, 1: 2.0}
#: How many episodes a warning lists before "and N more".
MAX_LISTED = 4


def _field(obj: Any, name: str) -> Any:
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


class GnssCollector:
    """Decoded ``foxglove.LocationFix`` messages, kept as compact arrays."""

    def __init__(self) -> None:
        self.t_ns = array("q")
        self.lat = array("d")
        self.lon = array("d")
        self.alt = array("d")
        self.std = array("d")

    def __len__(self) -> int:
        return len(self.t_ns)

    def add(self, obj: Any) -> None:
        """One message (a JSON dict or a protobuf message).

        Raises KeyError, TypeError or ValueError for a message without its
        timestamp or position fields (counted as undecodable by the reader).
        """
        ts = _field(obj, "timestamp")
        if ts is None:
            raise KeyError("timestamp")
        if isinstance(ts, dict):
            t_ns = int(ts["sec"]) * 1_000_000_000 + int(ts.get("nsec", 0))
        else:
            t_ns = int(ts.seconds) * 1_000_000_000 + int(ts.nanos)
        lat, lon = _field(obj, "latitude"), _field(obj, "longitude")
        alt = _field(obj, "altitude")
        self.t_ns.append(t_ns)
        self.lat.append(np.nan if lat is None else float(lat))
        self.lon.append(np.nan if lon is None else float(lon))
        self.alt.append(np.nan if alt is None else float(alt))
        self.std.append(horizontal_std_m(_field(obj, "position_covariance"),
                                         _field(obj, "position_covariance_type")))


def horizontal_std_m(cov: Any, cov_type: Any) -> float:
    """Horizontal 1-sigma (m) of a fix: ``sqrt(max(var_E, var_N))`` from the ENU
    covariance (m^2, row-major); NaN when the type is ``UNKNOWN`` (0) or the
    covariance is missing."""
    if cov is None or not int(cov_type or 0):
        return float("nan")
    c = list(cov)
    if len(c) < 5:
        return float("nan")
    var = max(float(c[0]), float(c[4]))
    return float(np.sqrt(var)) if var >= 0 else float("nan")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, end)`` index pairs (end exclusive) of the True runs."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _episodes(t_s: np.ndarray, runs: list[tuple[int, int]]) -> str:
    parts = [f"t={t_s[a]:.2f}-{t_s[b - 1]:.2f} s" for a, b in runs[:MAX_LISTED]]
    more = len(runs) - MAX_LISTED
    return ", ".join(parts) + (f" and {more} more" if more > 0 else "")


def _warn_masked(rec: Recording, t_s: np.ndarray, mask: np.ndarray, why: str,
                 channel: str) -> None:
    if not mask.any():
        return
    runs = _runs(mask)
    rec.warn(f"{int(mask.sum())} GNSS fix(es) masked, {why}, in {len(runs)} episode(s): "
             f"{_episodes(t_s, runs)}", channel, float(t_s[runs[0][0]]))


def _warn_gaps(rec: Recording, t_s: np.ndarray, channel: str) -> None:
    if t_s.size < 3:
        return
    dt = np.diff(t_s)
    limit = GAP_INTERVALS * float(np.median(dt))
    gap = np.flatnonzero(dt > limit)
    if gap.size:
        listed = ", ".join(f"t={t_s[i]:.2f}-{t_s[i + 1]:.2f} s" for i in gap[:MAX_LISTED])
        more = gap.size - MAX_LISTED
        rec.warn(f"GNSS fix lost (no fix for more than {limit:.3g} s) {gap.size} time(s): "
                 f"{listed}{f' and {more} more' if more > 0 else ''}", channel,
                 float(t_s[gap[0]]))


def _absurd(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return (~np.isfinite(lat) | ~np.isfinite(lon) | (np.abs(lat) > 90)
                | (np.abs(lon) > 180) | ((lat == 0) & (lon == 0)))


def mcap_series(col: GnssCollector, t0_ns: int, rec: Recording) -> GnssSeries | None:
    """The ``/gnss/fix`` series in time order, quality judged from the covariance."""
    if not len(col):
        return None
    t_ns = np.frombuffer(col.t_ns, dtype=np.int64)
    t_s = (t_ns - t0_ns) / 1e9
    arrays = [np.frombuffer(a, dtype=np.float64).copy() for a in
              (col.lat, col.lon, col.alt, col.std)]
    end = rec.t_end_s
    stray = (t_s < -STRAY_S) | (t_s > end + STRAY_S)
    if stray.any():
        rec.warn(f"{int(stray.sum())} GNSS fix(es) timed more than {STRAY_S:g} s outside the "
                 f"file's data (0 to {end:.3f} s) left out", GNSS_TOPIC, float(t_s[stray][0]))
    keep = ~stray
    order = np.argsort(t_s[keep], kind="stable")
    t_s = t_s[keep][order]
    lat, lon, alt, std = (a[keep][order] for a in arrays)
    lost = _absurd(lat, lon)
    judged = np.isfinite(std)
    with np.errstate(invalid="ignore"):
        float_fix = ~lost & judged & (std > FIXED_STD_M)
    _warn_masked(rec, t_s, lost, "no position (lost fix)", GNSS_TOPIC)
    _warn_masked(rec, t_s, float_fix, f"horizontal 1-sigma above {FIXED_STD_M:g} m from "
                 "position_covariance (float fix or worse)", GNSS_TOPIC)
    if (~judged & ~lost).any():
        first = float(t_s[np.argmax(~judged & ~lost)])
        rec.warn(f"{int((~judged & ~lost).sum())} GNSS fix(es) without a position covariance "
                 "(type UNKNOWN): their quality cannot be judged, used as they are",
                 GNSS_TOPIC, first)
    _warn_gaps(rec, t_s, GNSS_TOPIC)
    lat[lost], lon[lost] = np.nan, np.nan
    rec.record(f"GNSS: {t_s.size} fixes on {GNSS_TOPIC}, {int((~lost & ~float_fix).sum())} "
               f"used (quality from position_covariance, fixed below {FIXED_STD_M:g} m)")
    return GnssSeries(t_s, lat, lon, alt, std, ~lost & ~float_fix)


def csv_series(data: dict, t_rel: np.ndarray, rec: Recording) -> GnssSeries | None:
    """The fixes of the CSV columns: rows with a latitude, longitude or quality."""
    if LATITUDE_COLUMN not in data or LONGITUDE_COLUMN not in data:
        if (LATITUDE_COLUMN in data) != (LONGITUDE_COLUMN in data):
            rec.warn("only one of latitude_deg and longitude_deg present: no position read",
                     LATITUDE_COLUMN if LATITUDE_COLUMN in data else LONGITUDE_COLUMN, 0.0)
        return None
    lat = np.asarray(data[LATITUDE_COLUMN], dtype=np.float64)
    lon = np.asarray(data[LONGITUDE_COLUMN], dtype=np.float64)
    q = np.asarray(data.get(QUALITY_COLUMN, np.full(lat.size, np.nan)), dtype=np.float64)
    row = np.isfinite(lat) | np.isfinite(lon) | np.isfinite(q)
    if not row.any():
        return None
    order = np.argsort(t_rel[row], kind="stable")
    t_s, lat, lon, q = (a[row][order] for a in (t_rel, lat, lon, q))
    lost = _absurd(lat, lon) | (q == 0)
    good_q = np.isin(q, GGA_GOOD + GGA_COARSE)
    known = np.isfinite(q)
    bad_q = ~lost & known & ~good_q
    for code in np.unique(q[bad_q]):
        name = GGA_NAMES.get(int(code), "not a GGA code")
        _warn_masked(rec, t_s, bad_q & (q == code), f"gnss_quality {int(code)} ({name})",
                     QUALITY_COLUMN)
    _warn_masked(rec, t_s, lost, "no position or gnss_quality 0 (lost fix)", QUALITY_COLUMN)
    coarse = ~lost & np.isin(q, GGA_COARSE)
    if coarse.any():
        rec.warn(f"{int(coarse.sum())} GNSS fix(es) of metre-level accuracy (gnss_quality 1 "
                 "GPS or 2 DGPS): used, the map is coarser there", QUALITY_COLUMN,
                 float(t_s[np.argmax(coarse)]))
    if (~known & ~lost).any():
        rec.warn("GNSS fixes without gnss_quality: their quality cannot be judged, used as "
                 "they are", QUALITY_COLUMN, float(t_s[np.argmax(~known & ~lost)]))
    _warn_gaps(rec, t_s, QUALITY_COLUMN)
    std = np.array([GGA_STD_M.get(int(c), np.nan) if np.isfinite(c) else np.nan for c in q])
    valid = ~lost & ~bad_q
    lat[lost], lon[lost] = np.nan, np.nan
    rec.record(f"GNSS: {t_s.size} fixes in the CSV columns, {int(valid.sum())} used "
               "(quality from gnss_quality GGA codes)")
    return GnssSeries(t_s, lat, lon, np.full(t_s.size, np.nan), std, valid)


# -- writing ------------------------------------------------------------------------
def covariance(std_m: float) -> list[float]:
    """Diagonal ENU covariance (m^2) of a fix with horizontal 1-sigma ``std_m``
    (vertical twice that)."""
    v = float(std_m) ** 2
    return [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, 4.0 * v]


def fix_json(t_ns: int, lat: float, lon: float, alt: float, std_m: float) -> bytes:
    """One ``foxglove.LocationFix`` JSON message (all required fields)."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    known = bool(np.isfinite(std_m))
    cov = ",".join(repr(c) for c in covariance(std_m if known else 0.0))
    alt = float(alt) if np.isfinite(alt) else 0.0
    return (f'{{"timestamp":{{"sec":{sec},"nsec":{nsec}}},"frame_id":"gnss",'
            f'"latitude":{float(lat)!r},"longitude":{float(lon)!r},"altitude":{alt!r},'
            f'"position_covariance":[{cov}],"position_covariance_type":{2 if known else 0}}}'
            ).encode()


def fix_protobuf(cls: type, t_ns: int, lat: float, lon: float, alt: float,
                 std_m: float) -> bytes:
    """One ``foxglove.LocationFix`` protobuf message."""
    known = bool(np.isfinite(std_m))
    msg = cls(frame_id="gnss", latitude=float(lat), longitude=float(lon),
              altitude=float(alt) if np.isfinite(alt) else 0.0,
              position_covariance=covariance(std_m if known else 0.0),
              position_covariance_type=2 if known else 0)
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    msg.timestamp.seconds, msg.timestamp.nanos = sec, nsec
    return msg.SerializeToString(deterministic=True)


def gga_code(std_m: np.ndarray, valid: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """The GGA code a receiver would report: 4 fixed, 5 float, 0 lost."""
    code = np.where(valid, 4, 5)
    return np.where(np.isfinite(lat), code, 0)
