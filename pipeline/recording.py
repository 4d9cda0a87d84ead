"""The in-memory recording of one log file: channels, pass windows, warnings.

Like a seismology trace: per channel a float array, its start time, sample rate
and per-sample quality flags, plus a header (source, sha256, machine, sensor
names, warnings) and a record of the processing applied. numpy only.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import format_issue

#: Uniformly sampled accelerometer channels, by contract topic.
ACCEL_TOPICS = {
    "/drum/accel": "drum_accel",
    "/frame/front/accel": "frame_front_accel",
    "/frame/rear/accel": "frame_rear_accel",
}
SPEED_TOPIC = "/vibrator/speed"
PASS_TOPIC = "/pass/event"
#: Contract v2's optional eccentric phase pulse, and its CSV column.
PHASE_TOPIC = "/vibrator/phase"
PHASE_COLUMN = "phase_pulse"
#: Contract v3's optional amplitude setting in force, and its CSV column.
AMPLITUDE_TOPIC = "/vibrator/amplitude"
AMPLITUDE_COLUMN = "m0r_kgm"
ACCEL_CHANNELS = tuple(ACCEL_TOPICS.values())
#: CSV column of each accelerometer channel (contract section 2).
CSV_COLUMNS = {
    "drum_accel": "drum_accel_mps2",
    "frame_front_accel": "frame_front_accel_mps2",
    "frame_rear_accel": "frame_rear_accel_mps2",
}

# Per-sample quality flags (bits); a sample is valid when its flags are 0.
FLAG_NAN = np.uint8(1)  # NaN or null in the log
FLAG_DROPPED = np.uint8(2)  # lost block (gap in seq or in time)
FLAG_CLIPPED = np.uint8(4)  # run at the sensor's rail
FLAG_TRUNCATED = np.uint8(8)  # after the point where the file was cut
FLAG_ABSURD = np.uint8(16)  # a value no sensor of the machine can give (out of range)
FLAG_CONFLICT = np.uint8(32)  # two publishers of the channel disagree on the sample


def rpm_to_rad_s(rpm: np.ndarray | float) -> np.ndarray | float:
    """Shaft speed: ``omega = 2 pi rpm / 60`` (rad/s)."""
    return np.asarray(rpm, dtype=float) * (2.0 * np.pi / 60.0)


#: A log's first sample from the epoch to this (1990-01-01, ns since the
#: epoch) has no clock time: its times count from its start or from the
#: logger's boot. Before the epoch is a clock's claim, however odd, and is shown.
CLOCK_AFTER_NS = 631_152_000 * 10**9


def iso_time(t0_ns: int, t_s: float) -> str:
    """UTC ISO 8601 time of ``t_s`` seconds after the epoch time ``t0_ns``."""
    try:
        ts = _dt.datetime.fromtimestamp(0, _dt.UTC) + _dt.timedelta(
            microseconds=round(t0_ns / 1e3 + t_s * 1e6)
        )
    except (OverflowError, ValueError):
        return "out-of-range time"
    return ts.isoformat().replace("+00:00", "Z")


@dataclass(frozen=True)
class Channel:
    """A uniformly sampled channel.

    Attributes
    ----------
    name : str
        ``drum_accel``, ``frame_front_accel`` or ``frame_rear_accel``.
    t0_s : float
        Time of sample 0, seconds from the recording's time zero.
    rate_hz : float
        Sample rate (Hz).
    values : ndarray, float32 or float64
        Samples (m/s^2); invalid samples hold NaN.
    flags : ndarray, uint8
        Per-sample quality bits (``FLAG_*``); 0 is valid. Read-only in a
        recording read from a file (:meth:`compact`): copy before changing.
    sensor : str
        Sensor name from the log, if any.
    """

    name: str
    t0_s: float
    rate_hz: float
    values: np.ndarray
    flags: np.ndarray
    sensor: str = ""
    unit: str = "m/s^2"

    def __len__(self) -> int:
        return int(self.values.size)

    @property
    def valid(self) -> np.ndarray:
        return self.flags == 0

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def t_end_s(self) -> float:
        """Time just after the last sample."""
        return self.t0_s + self.values.size / self.rate_hz

    def times_s(self) -> np.ndarray:
        return self.t0_s + np.arange(self.values.size) / self.rate_hz

    def index_of(self, t_s: float) -> int:
        """Sample index at or after ``t_s``, clipped to the channel."""
        i = int(np.ceil((t_s - self.t0_s) * self.rate_hz - 1e-9))
        return min(max(i, 0), self.values.size)

    def window(self, t_start_s: float, t_end_s: float) -> Channel:
        """The samples with ``t_start_s <= t < t_end_s`` (views, no copy)."""
        i0, i1 = self.index_of(t_start_s), self.index_of(t_end_s)
        return Channel(self.name, self.t0_s + i0 / self.rate_hz, self.rate_hz,
                       self.values[i0:i1], self.flags[i0:i1], self.sensor, self.unit)

    def count(self, flag: np.uint8) -> int:
        return int(np.count_nonzero(self.flags & flag))

    def compact(self) -> Channel:
        """This channel, its flags a read-only view of one zero byte when no
        sample is flagged (else itself).

        A clean channel's flags say nothing, yet take a byte per sample: 108 MB
        for ten hours of three channels at 1 kHz, held through the analysis.
        The view slices, compares and masks as the array did; only writing
        into it fails (copy it first, as for any recording's flags).
        """
        if self.flags.any():
            return self
        return replace(self, flags=np.broadcast_to(np.uint8(0), self.flags.shape))


@dataclass(frozen=True)
class SpeedSeries:
    """The vibrator speed pickup: irregular samples, as logged (not lag-corrected)."""

    t_s: np.ndarray  # float64, seconds from time zero, increasing
    rpm: np.ndarray  # float64; NaN where the sample was invalid

    @property
    def omega_rad_s(self) -> np.ndarray:
        return rpm_to_rad_s(self.rpm)

    def window(self, t_start_s: float, t_end_s: float) -> SpeedSeries:
        i0, i1 = np.searchsorted(self.t_s, [t_start_s, t_end_s])
        return SpeedSeries(self.t_s[i0:i1], self.rpm[i0:i1])


@dataclass(frozen=True)
class AmplitudeSeries:
    """The amplitude setting in force (contract v3 ``/vibrator/amplitude``, CSV
    ``m0r_kgm``): each entry holds from its time until the next."""

    t_s: np.ndarray  # float64, seconds from time zero, increasing
    m0r_kgm: np.ndarray  # float64, the eccentric moment of the setting (kg m)

    def at(self, t_s: np.ndarray | float) -> np.ndarray:
        """The setting in force at ``t_s`` (kg m); NaN before the first entry.

        Examples
        --------
        >>> a = AmplitudeSeries(np.array([0.0, 10.0]), np.array([2.0, 1.0]))
        >>> a.at(np.array([-1.0, 0.0, 9.9, 10.0])).tolist()
        [nan, 2.0, 2.0, 1.0]
        """
        t = np.asarray(t_s, float)
        i = np.searchsorted(self.t_s, t, side="right") - 1
        held = self.m0r_kgm[np.clip(i, 0, None)] if self.m0r_kgm.size else np.full(t.shape, np.nan)
        return np.where(i >= 0, held, np.nan)

    def window(self, t_start_s: float, t_end_s: float) -> AmplitudeSeries:
        """The entries in force anywhere in ``[t_start_s, t_end_s)``: the one
        holding at the start, then the changes inside."""
        i0 = max(int(np.searchsorted(self.t_s, t_start_s, side="right")) - 1, 0)
        i1 = int(np.searchsorted(self.t_s, t_end_s, side="left"))
        return AmplitudeSeries(self.t_s[i0:i1], self.m0r_kgm[i0:i1])


@dataclass(frozen=True)
class PassMarker:
    """A ``/pass/event`` (or CSV ``pass`` column) boundary."""

    t_s: float
    pass_no: int
    event: str  # "start" or "end"


@dataclass(frozen=True)
class DataIssue:
    """A warning about the data, named by file, channel and time."""

    file: str
    message: str
    channel: str | None = None
    t_s: float | None = None
    t_iso: str | None = None
    kind: str = "warning"

    def __str__(self) -> str:
        return format_issue(self.file, self.message, self.channel, self.t_s, self.t_iso)


@dataclass(frozen=True)
class PassWindow:
    """One pass: its window and the sub-windows of the vibrator's speed profile.

    Each sub-window is ``(t_start_s, t_end_s)`` or ``None`` when missing.
    """

    index: int  # 1-based, in time order
    t_start_s: float
    t_end_s: float
    run_up: tuple[float, float] | None
    steady: tuple[float, float] | None
    run_down: tuple[float, float] | None
    incomplete: bool = False
    found_by: str = "speed"  # "markers", "speed" or "energy"
    notes: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True)
class GnssSeries:
    """Antenna positions: WGS84 degrees, ellipsoidal height (m), and per fix its
    horizontal 1-sigma (m, NaN unknown) and validity (False: lost or float fix,
    named in a warning)."""

    t_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    horizontal_std_m: np.ndarray
    valid: np.ndarray


@dataclass
class Recording:
    """One log file in memory, or a logger's rotated files joined
    (:mod:`pipeline.io.join`; then ``source`` and ``path`` name the first).

    ``t0_ns`` is the epoch time of time zero, the recording's first sample;
    every ``*_s`` time in the project counts from it.
    """

    source: str  # file name, for messages and tables
    path: str
    sha256: str
    format: str  # "mcap" or "csv"
    t0_ns: int
    machine: object | None  # pipeline.model.Machine; typed loosely to keep numpy-only
    machine_source: str  # where the parameters came from
    channels: dict[str, Channel]
    speed: SpeedSeries | None
    pass_markers: list[PassMarker] = field(default_factory=list)
    complete_until_s: float | None = None  # set when the file was cut short
    warnings: list[DataIssue] = field(default_factory=list)
    processing: list[str] = field(default_factory=list)
    sensors: dict[str, str] = field(default_factory=dict)
    #: Instants of the eccentric's phase pulse (contract v2 ``/vibrator/phase``),
    #: seconds from time zero, as logged (``phase_pulse_delay_s`` not yet taken
    #: off); None when the log has none.
    phase_pulse_t_s: np.ndarray | None = None
    #: GNSS fixes of the antenna (contract v2 ``/gnss/fix``); None without.
    gnss: GnssSeries | None = None
    #: The amplitude setting in force (contract v3 ``/vibrator/amplitude``);
    #: None when the log does not say.
    amplitude: AmplitudeSeries | None = None

    @property
    def t_end_s(self) -> float:
        """End of the last sample of any channel."""
        ends = [c.t_end_s for c in self.channels.values()]
        if self.speed is not None and self.speed.t_s.size:
            ends.append(float(self.speed.t_s[-1]))
        return max(ends) if ends else 0.0

    @property
    def has_clock(self) -> bool:
        """The log's times are clock times (:data:`CLOCK_AFTER_NS`)."""
        return not 0 <= self.t0_ns < CLOCK_AFTER_NS

    def iso(self, t_s: float) -> str:
        """The clock time of ``t_s`` (s from the first sample) in ISO 8601 UTC, or
        ``no clock time`` for a log whose times are relative (a CSV's
        ``time_s`` from 0: it would read as 1970-01-01)."""
        if not self.has_clock:
            return "no clock time"
        return iso_time(self.t0_ns, t_s)

    def warn(self, message: str, channel: str | None = None, t_s: float | None = None) -> None:
        """Record a warning naming this file, the channel and the time."""
        clock = t_s is not None and self.has_clock
        self.warnings.append(DataIssue(self.source, message, channel, t_s,
                                       self.iso(t_s) if clock else None))

    def record(self, step: str) -> None:
        """Append a step to the processing record."""
        self.processing.append(step)
