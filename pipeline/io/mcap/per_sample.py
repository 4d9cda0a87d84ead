"""Per-sample messages (one value per message: ROS 2 ``sensor_msgs/msg/Imu``,
``std_msgs/msg/Float64``, a vendor's JSON) into contract channels, by an input mapping.

Per message only the value and its time are kept (``array`` buffers). The
time is the message's own stamp (a ROS ``{sec, nanosec}`` stamp or a number
in ``time_unit``); the logger's ``log_time`` only where the mapping says
``time = "log_time"``. Accelerations then become a uniform channel whose
rate and gaps come from the stamps (:mod:`pipeline.io.grid`), as blocks do.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from typing import Any

import numpy as np

from ...recording import FLAG_CLIPPED, FLAG_DROPPED, FLAG_NAN
from ..assemble import Assembled, clip_runs
from ..grid import GridError, first_of_each, fit_grid
from ..input_map import EVENT_NAMES, LOG_TIME, TIME_UNITS, ChannelMap

Warn = Callable[[str, int | None], None]  # (message, epoch ns or None)


def field_at(obj: Any, path: str) -> Any:
    """The value at dotted ``path`` in a decoded message (dicts or attributes)."""
    for part in path.split("."):
        if isinstance(obj, dict):
            if part not in obj:
                raise KeyError(f"no field {part!r} (path {path!r})")
            obj = obj[part]
        elif hasattr(obj, part):
            obj = getattr(obj, part)
        else:
            raise KeyError(f"no field {part!r} (path {path!r})")
    return obj


#: Seconds and nanoseconds of a stamp struct: ROS 2, Foxglove JSON, protobuf Timestamp.
STAMP_PARTS = (("sec", "nanosec"), ("sec", "nsec"), ("seconds", "nanos"))


def stamp_ns(value: Any, unit: str) -> int:
    """Epoch ns of a stamp: a ``{sec, nanosec}`` struct (ROS 2; also ``{sec, nsec}``,
    ``{seconds, nanos}``), or a number in ``unit``."""
    def part(name: str) -> Any:
        return value.get(name) if isinstance(value, dict) else getattr(value, name, None)

    for sec, frac in STAMP_PARTS:
        if part(sec) is not None and part(frac) is not None:
            return int(part(sec)) * 1_000_000_000 + int(part(frac))
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"stamp {value!r} is not a time")
    if isinstance(value, int) and unit == "ns":
        return value
    return round(value * TIME_UNITS[unit] * 1e9)


class _Series:
    """The samples of one mapped channel, as read."""

    def __init__(self, m: ChannelMap) -> None:
        self.map = m
        self.t_ns = array("q")
        self.values = array("d")
        self.bad = 0
        self.first_bad: tuple[int, str] | None = None  # (log time, why)


class SampleCollector:
    """Values and times of the mapped channels, message by message."""

    def __init__(self, by_topic: dict[str, list[ChannelMap]]) -> None:
        self.series = {m.channel: _Series(m) for ms in by_topic.values() for m in ms}
        self._by_topic = {t: [self.series[m.channel] for m in ms] for t, ms in by_topic.items()}

    def add(self, topic: str, obj: Any, log_time_ns: int) -> None:
        """Take each mapped channel's value and time from one decoded message."""
        for s in self._by_topic.get(topic, ()):
            m = s.map
            try:
                t = (log_time_ns if m.time == LOG_TIME
                     else stamp_ns(field_at(obj, m.time), m.time_unit))
                raw = field_at(obj, m.field)
                v = np.nan if raw is None else float(raw)
            except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as err:
                s.bad += 1
                if s.first_bad is None:
                    s.first_bad = (log_time_ns, str(err).strip("'\""))
                continue
            s.t_ns.append(t)
            s.values.append(v * m.factor - m.offset)

    def add_many(self, topic: str, fields: dict[str, np.ndarray], stamps: dict[str, np.ndarray],
                 log_time_ns: np.ndarray) -> None:
        """Take each mapped channel's values and times from a batch of messages:
        ``fields[path]`` the values, ``stamps[path]`` a ``{sec, nanosec}`` stamp as
        epoch ns (a numeric time field is in ``fields``)."""
        for s in self._by_topic.get(topic, ()):
            m = s.map
            if m.time == LOG_TIME:
                t = log_time_ns
            elif m.time in stamps:
                t = stamps[m.time]
            else:
                t = np.round(fields[m.time] * (TIME_UNITS[m.time_unit] * 1e9)).astype(np.int64)
            s.t_ns.frombytes(np.asarray(t, np.int64).tobytes())
            s.values.frombytes((fields[m.field] * m.factor - m.offset).tobytes())

    def paths(self, topic: str) -> list[str]:
        """The field paths the mapping reads from a topic (values and times)."""
        out = []
        for s in self._by_topic.get(topic, ()):
            out += [s.map.field] + ([] if s.map.time == LOG_TIME else [s.map.time])
        return list(dict.fromkeys(out))

    def report(self, topics: dict[str, tuple[str, str]], warn: Callable[[str, str, int], None]
               ) -> None:
        """Warnings for messages whose value or time could not be taken."""
        for s in self.series.values():
            if s.first_bad is None:
                continue
            schema = topics.get(s.map.topic, ("?", "?"))[0]
            hint = ("; the message has no stamp: set time = \"log_time\" in "
                    f"[input.{s.map.channel}] to take the logger's time"
                    if "no field" in s.first_bad[1] and s.map.time in s.first_bad[1] else "")
            warn(s.map.channel, f"{s.bad} {schema} message(s) on {s.map.topic} without a "
                 f"usable value: {s.first_bad[1]}{hint} (the first at this log time)",
                 s.first_bad[0])

    def arrays(self, channel: str) -> tuple[np.ndarray, np.ndarray]:
        """Times (epoch ns) and values of one channel, in arrival order."""
        s = self.series[channel]
        return (np.frombuffer(s.t_ns, dtype=np.int64), np.frombuffer(s.values, dtype=np.float64))

    def accel_channels(self) -> list[str]:
        return [c for c in self.series if c not in EVENT_NAMES
                and len(self.series[c].t_ns)]


def assemble_samples(name: str, t_ns: np.ndarray, values: np.ndarray, warn: Warn
                     ) -> Assembled | None:
    """A uniform channel from per-sample times (epoch ns) and values.

    The grid's rate is fitted to the stamps; out-of-order samples are put back
    in place, repeated stamps dropped and gaps flagged ``FLAG_DROPPED``, each
    with a warning. None (with a warning) when the stamps give no grid.
    """
    if t_ns.size < 2:
        warn(f"{t_ns.size} sample(s): too few for a sample rate; channel left out",
             int(t_ns[0]) if t_ns.size else None)
        return None
    t_min = int(t_ns.min())
    t_rel = (t_ns - t_min) / 1e9
    try:
        idx, rate = fit_grid(t_rel, "the stamps", "channel")
    except GridError as err:
        warn(f"{err}; channel left out", None if err.t_s is None else t_min + round(err.t_s * 1e9))
        return None
    if np.any(np.diff(t_ns) < 0):
        warn(f"{int(np.count_nonzero(np.diff(t_ns) < 0))} message(s) out of stamp order; "
             "placed by their stamps", int(t_ns[1:][np.diff(t_ns) < 0][0]))
    uniq = first_of_each(idx)
    if not uniq.all():
        warn(f"{int((~uniq).sum())} repeated sample(s) (same stamp) dropped",
             int(t_ns[~uniq][0]))
    at, v = idx[uniq], values[uniq]
    n_grid = int(at.max()) + 1
    out = np.full(n_grid, np.nan, dtype=np.float32)
    flags = np.full(n_grid, FLAG_DROPPED, dtype=np.uint8)
    out[at] = v
    flags[at] = 0
    # infinite values are absurd ones, masked and named by .limits
    nan = (flags == 0) & np.isnan(out)
    flags[nan] = FLAG_NAN
    out[nan] = np.nan
    ns_per = 1e9 / rate
    if n_grid > at.size:
        first = int(np.argmax(flags == FLAG_DROPPED))
        warn(f"{n_grid - at.size} sample(s) missing (gaps in the stamps); marked dropped",
             t_min + round(first * ns_per))
    if nan.any():
        warn(f"{int(nan.sum())} NaN/null sample(s) masked", t_min + round(np.argmax(nan) * ns_per))
    clip = clip_runs(out, flags)
    for s, e in clip:
        flags[s:e] |= FLAG_CLIPPED
    if clip:
        warn(f"{sum(e - s for s, e in clip)} sample(s) clipped at the rail masked",
             t_min + round(clip[0][0] * ns_per))
    return Assembled(name, t_min, rate, out, flags)
