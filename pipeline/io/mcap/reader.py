"""Read a contract MCAP log into a :class:`~pipeline.recording.Recording`.

Messages are decoded with the schema found in the file, through the ``mcap``
library's decoder factories, and collected per topic by
:mod:`pipeline.io.mcap.collect`. No compiled-in message class is used, so
both encodings read through one path.

Topics an input mapping names (per-sample messages such as ROS 2
``sensor_msgs/msg/Imu`` in CDR, or a vendor's JSON) are read through
:mod:`pipeline.io.mcap.mapped`; a file with no usable data is refused naming
its topics with their schemas and encodings (:mod:`pipeline.io.refusals`).

Records come from :mod:`pipeline.io.mcap.scan`, which survives files cut
short and damaged chunks; blocks become uniform channels in
:mod:`pipeline.io.assemble`. Messages stream through: per channel only compact
arrays are kept.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ...errors import InputError
from ...model.machine import MachineError
from ...recording import ACCEL_TOPICS, AMPLITUDE_TOPIC, PHASE_TOPIC, SPEED_TOPIC, Recording
from ..gnss import mcap_series
from ..input_map import InputMap
from ..limits import mask_absurd
from ..machine_file import METADATA_SOURCE, resolve_machine, unknown_metadata_keys
from ..refusals import mcap_refusal
from ..regular import open_regular, sha256_of
from .channels import (
    accel_channels,
    amplitude_series,
    correct_clock,
    drop_stray_speed,
    markers,
    missing,
    pad_truncated,
    phase_pulses,
    speed_series,
)
from .collect import (  # noqa: F401 (EXPECTED_SCHEMA and the decoders, named from here too)
    EXPECTED_SCHEMA,
    Collector,
    JsonDecoderFactory,
    collect,
    decoder_factories,
)
from .mapped import Mapped
from .scan import MAGIC, ScanState

NAME = "mcap"
SUFFIXES = (".mcap",)


def detect(path: str | os.PathLike) -> bool:
    """True when the file starts with the MCAP magic bytes."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_map: InputMap | None = None, t_zero_ns: int | None = None) -> Recording:
    """Read one MCAP log: the contract's topics, and those an input mapping names.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file: chunked or not, chunks uncompressed, lz4 or zstd,
        with or without summary and index, possibly cut short or damaged.
    machine_file : path-like, optional
        ``--machine FILE``; wins over ``<stem>.machine.toml`` beside the log,
        which wins over the ``roller`` metadata record.
    input_map : InputMap, optional
        Topics of per-sample messages (ROS 2 ``sensor_msgs/msg/Imu``, a
        vendor's JSON) for contract channels (:mod:`pipeline.io.input_map`).
    t_zero_ns : int, optional
        Time zero (ns since the epoch) when the file continues a recording
        (a logger's rotated file, :mod:`pipeline.io.join`): every time, in
        the warnings' words too, then counts from the recording's start.

    Returns
    -------
    Recording
        Time zero ``t0_ns`` is the earliest sample of any channel, unless given. Problems with
        the data are in ``recording.warnings``; ``complete_until_s`` is set when
        the file was cut short.

    Raises
    ------
    InputError
        Not an MCAP file, unreadable, no contract data at all, or no usable
        machine parameters.
    """
    p = Path(path)
    source = p.name
    try:
        with open_regular(p) as fh:
            size = os.fstat(fh.fileno()).st_size
            sha = sha256_of(fh, size)
            fh.seek(0)
            if fh.read(len(MAGIC)) != MAGIC:
                raise InputError(source, "not an MCAP file (no MCAP magic bytes at the start)")
            state = ScanState(size=size, issues=[])
            mapped = Mapped(input_map, JsonDecoderFactory())
            col, info = collect(fh, state, mapped)
        grown = p.stat().st_size - size
    except OSError as err:
        raise InputError(source, f"cannot read file: {err.strerror or err}") from None
    rec = _recording(p, sha, size, col, state, info, mapped, t_zero_ns)
    if grown > 0:
        rec.warn(f"the file grew by {grown} bytes while it was read (still being written?): "
                 f"its first {size} bytes are analyzed", None, rec.t_end_s)
    _machine(rec, p, machine_file, col.metadata)
    mask_absurd(rec)
    return rec


def _recording(p: Path, sha: str, size: int, col: Collector, state: ScanState,
               info: dict, mapped: Mapped, t_zero_ns: int | None = None) -> Recording:
    """The Recording (without machine) from what was collected."""
    pending: list[tuple[str | None, str, int | None]] = []  # warnings before t0 is known
    # the mapped per-sample channels join the contract's before any is re-timed
    built = accel_channels(col, pending,
                           lambda b: mapped.build(col, b, pending, info["topics"]))
    correct_clock(col, built, pending)
    spans = [(a.origin_ns, a.end_ns) for a in built.values() if a is not None]
    drop_stray_speed(col, spans, pending)
    t_first = [a for a, _ in spans]
    if len(col.speed_t_ns):
        t_first.append(min(col.speed_t_ns))
    if not t_first:
        raise InputError(p.name, _refusal(state, info, mapped))
    t0_ns = int(min(t_first) if t_zero_ns is None else t_zero_ns)
    rec = Recording(source=p.name, path=str(p), sha256=sha, format=NAME, t0_ns=t0_ns,
                    machine=None, machine_source="", channels={}, speed=None)
    rec.record(f"read {p.name} ({size} bytes) with pipeline.io.mcap.reader: "
               + ", ".join(info["layout"]))
    if mapped.map is not None:
        rec.record(mapped.describe())

    def rel(t_ns: int | None) -> float | None:
        return None if t_ns is None else (int(t_ns) - t0_ns) / 1e9

    _report_scan(rec, state, info, rel)
    for name, msg, t_ns in pending:
        rec.warn(msg, name, rel(t_ns))
    for topic, name in ACCEL_TOPICS.items():
        if name not in built:
            missing(rec, mapped.topic_of(name, topic))
        elif built[name] is not None:
            rec.channels[name] = built[name].channel(t0_ns)
            if built[name].sensor:
                rec.sensors[name] = built[name].sensor
    rec.speed = speed_series(col, t0_ns, rec)
    rec.pass_markers = markers(col, t0_ns, rec)
    rec.phase_pulse_t_s = phase_pulses(col, t0_ns, rec, mapped.topic_of("phase_pulse",
                                                                        PHASE_TOPIC))
    rec.gnss = mcap_series(col.gnss, t0_ns, rec)
    rec.amplitude = amplitude_series(col, t0_ns, rec, mapped.topic_of("amplitude",
                                                                      AMPLITUDE_TOPIC))
    _cut(rec, state, size)
    if col.metadata_conflict is not None:
        offset, t_ns = col.metadata_conflict
        rec.warn("several differing 'roller' metadata records; the first is used "
                 f"({_position(offset, rel(t_ns))})", None, rel(t_ns))
    rec.record("assembled " + ", ".join(f"{c.name} ({c.rate_hz:g} Hz, {len(c)} samples)"
                                        for c in rec.channels.values()))
    return rec


def _cut(rec: Recording, state: ScanState, size: int) -> None:
    """A file cut short: where its data end, the channels padded to the cut."""
    issue = next((i for i in state.issues if i.kind == "truncated"), None)
    if issue is None:
        return
    ends = [c.t_end_s for c in rec.channels.values()]
    if not ends and rec.speed is not None and rec.speed.t_s.size:
        ends = [float(rec.speed.t_s[-1])]
    rec.complete_until_s = min(ends) if ends else 0.0
    pad_truncated(rec)
    rec.warn(f"data end early, at byte {issue.offset} of {size} ({issue.message}; "
             "file cut short?): every complete message before kept; data complete until "
             f"t={rec.complete_until_s:.3f} s", None, rec.complete_until_s)


def _report_scan(rec: Recording, state: ScanState, info: dict,
                 rel: Callable[[int | None], float | None]) -> None:
    """Warnings for damaged records and chunks, undecodable messages and channels."""
    for issue in state.issues:
        if issue.kind == "corrupt_chunk":
            rec.warn(f"{issue.message}; messages logged from t={rel(issue.start_ns):.3f} s to "
                     f"t={rel(issue.end_ns):.3f} s lost (masked as dropped)", None,
                     rel(issue.start_ns))
        elif issue.kind not in ("truncated",):
            t_s = rel(issue.after_ns)
            rec.warn(f"{issue.message} ({_position(issue.offset, t_s, issue.message)})", None,
                     t_s)
    for topic, (count, t_ns, err) in info["bad"].items():
        rec.warn(f"{count} undecodable message(s) skipped: {err}", topic, rel(t_ns))
    for topic, (why, offset) in info["unusable"].items():
        count, t_ns = info["skipped"].get(topic, (0, None))
        if t_ns is None:
            rec.warn(f"channel not decodable, left out: {why} (no message of it read; t "
                     f"unknown, channel record at byte {offset})", topic)
        else:
            rec.warn(f"channel not decodable, left out: {why} ({count} message(s) skipped, "
                     "the first at this time)", topic, rel(t_ns))


def _position(offset: int, t_s: float | None, message: str = "") -> str:
    """Where a problem without a time of its own sits: its byte (unless ``message``
    names it), and the time of the last message read before it, or ``t unknown``."""
    if t_s is None:
        return f"t unknown: no message read before byte {offset}"
    at = "" if f"byte {offset}" in message else f"at byte {offset}; "
    return f"{at}the time is that of the last message read before it"


def _refusal(state: ScanState, info: dict, mapped: Mapped) -> str:
    """The refusal of a file with no usable data: its topics, schemas and encodings."""
    lost = "; ".join(i.message for i in state.issues[:3])
    expected = [*mapped.by_topic, *mapped.renames,
                *(t for t in EXPECTED_SCHEMA if not mapped.leaves_out(t)
                  and t not in mapped.by_topic and t not in mapped.renames)]
    # each channel's topic, as the mapping names it, for the closest-match hint
    wanted = {name: mapped.topic_of(name, topic) for topic, name in ACCEL_TOPICS.items()}
    wanted["vibrator_rpm"] = mapped.topic_of("vibrator_rpm", SPEED_TOPIC)
    unusable = {t: why for t, (why, _) in info["unusable"].items()}
    return mcap_refusal(expected, info["topics"], unusable, lost, wanted)


def _machine(rec: Recording, path: Path, machine_file, metadata: dict | None) -> None:
    try:
        rec.machine, rec.machine_source = resolve_machine(path, machine_file, metadata)
    except InputError:
        raise
    except MachineError as err:
        raise InputError(rec.source, f"machine parameters: {err}") from None
    rec.record(f"machine from {rec.machine_source}")
    if metadata and rec.machine_source == METADATA_SOURCE:
        for problem in unknown_metadata_keys(metadata):
            rec.warn(f"{problem}: ignored")
