"""Values no sensor of the machine can give: found, masked and named.

A good file may hold a few impossible values among valid ones (an overflowed
ADC count written as ``1e308``, ``inf``, a speed of ``-3000`` rpm). Like NaN
they are masked, each channel's stretch named with its count and its first and
last time, and the valid data beside them are kept.

The bounds (see ``docs/method.md``, ingest):

- accelerations beyond the sensor's declared range (``drum_range_mps2``,
  ``frame_range_mps2``) by more than ``RANGE_MARGIN``; absent a declared
  range, beyond ``DEFAULT_ACCEL_LIMIT_MPS2`` or, for a machine whose eccentric
  drives harder, ``DRIVE_FACTOR`` times the drum's own drive
  ``m0r omega_max^2 / m1``;
- vibrator speeds above ``rpm_max`` by more than ``RPM_MARGIN``, or, absent
  ``rpm_max``, above ``DEFAULT_RPM_LIMIT``;
- negative speeds: the contract's pickup gives the shaft speed, a magnitude
  (an eccentric turning the other way still reads positive), so a negative
  reading is an error of the pickup or the logger, not a direction.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..recording import (
    ACCEL_CHANNELS,
    FLAG_ABSURD,
    FLAG_CLIPPED,
    SPEED_TOPIC,
    Channel,
    Recording,
    rpm_to_rad_s,
)
from .clip import clip_runs, runs

#: A sensor's output may sit a little past its nominal range (the logger's
#: scaling of the converter's full count); beyond this factor it cannot.
RANGE_MARGIN = 1.02
#: Absent a declared range: about 500 g, the top of the ranges of the
#: accelerometers mounted on vibratory drums (50 to 500 g). A drum in jump
#: mode reaches a few tens of g; the frame far less.
DEFAULT_ACCEL_LIMIT_MPS2 = 5000.0
#: A machine with a stronger drive than usual gets this many times its drum's
#: own drive acceleration at the top speed (the response at resonance and
#: the impacts of a jumping drum stay well within it).
DRIVE_FACTOR = 10.0
#: A speed pickup reading may overshoot the governed top speed a little.
RPM_MARGIN = 1.10
#: Absent ``rpm_max``: 6000 rpm (100 Hz). Roller vibrators run at 25 to 70 Hz;
#: above 100 Hz the lumped model (a rigid drum on a soil spring) is beyond its
#: reach and no vibrator gets there.
DEFAULT_RPM_LIMIT = 6000.0
#: Samples scanned at once (bounds the temporaries on a long channel).
SCAN_SAMPLES = 1 << 20

FRAME_CHANNELS = tuple(c for c in ACCEL_CHANNELS if c != "drum_accel")


@dataclasses.dataclass(frozen=True)
class Limits:
    """Largest believable magnitudes: per accelerometer channel (m/s^2) and the
    vibrator speed (rpm), each with the reason in words."""

    accel_mps2: dict[str, tuple[float, str]]
    rpm: tuple[float, str]


def _attr(machine: object | None, key: str) -> float:
    v = getattr(machine, key, math.nan) if machine is not None else math.nan
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) and v > 0 else math.nan


def limits_for(machine: object | None) -> Limits:
    """The bounds for ``machine`` (a :class:`~pipeline.model.Machine`, or None).

    Examples
    --------
    >>> from pipeline.model import Machine
    >>> lim = limits_for(Machine.paper())
    >>> lim.accel_mps2["drum_accel"][0], lim.rpm[0]
    (5000.0, 6000.0)
    """
    rpm_max = _attr(machine, "rpm_max")
    if math.isnan(rpm_max):
        rpm = (DEFAULT_RPM_LIMIT, f"above {DEFAULT_RPM_LIMIT:g} rpm, beyond any roller "
                                  "vibrator (no rpm_max declared)")
    else:
        rpm = (RPM_MARGIN * rpm_max, f"above {RPM_MARGIN * rpm_max:g} rpm, beyond the "
                                     f"declared rpm_max = {rpm_max:g} rpm")
    m0r, m1 = _attr(machine, "m0r_kgm"), _attr(machine, "m1_kg")
    drive = DRIVE_FACTOR * m0r * float(rpm_to_rad_s(rpm[0])) ** 2 / m1
    default = DEFAULT_ACCEL_LIMIT_MPS2
    why = f"beyond {default:g} m/s^2, the top of the range of a roller's accelerometers"
    if math.isfinite(drive) and drive > default:
        default = drive
        why = (f"beyond {default:.6g} m/s^2, {DRIVE_FACTOR:g} times the drum's drive "
               "m0r*omega^2/m1 at the top speed")
    accel = {}
    for name in ACCEL_CHANNELS:
        key = "drum_range_mps2" if name == "drum_accel" else "frame_range_mps2"
        declared = _attr(machine, key)
        accel[name] = ((RANGE_MARGIN * declared, f"beyond the sensor's range, {key} = "
                        f"{declared:g} m/s^2") if not math.isnan(declared)
                       else (default, why + f" (no {key} declared)"))
    return Limits(accel, rpm)


def _span_text(rec: Recording, t_first: float, t_last: float, n_runs: int) -> str:
    """When the masked samples lie: first and last time, and in how many runs."""
    if t_last <= t_first:
        return f"at t={t_first:.3f} s"
    return (f"from t={t_first:.3f} s to t={t_last:.3f} s ({rec.iso(t_last)}), "
            f"in {n_runs} run(s)")


def _range_text(lo: float, hi: float, unit: str) -> str:
    return f"{lo:.6g} {unit}" if lo == hi else f"{lo:.6g} to {hi:.6g} {unit}"


def _writable(ch: Channel) -> Channel:
    """``ch``, or a copy of the arrays of it that cannot be written (a
    compacted channel's flags, :meth:`Channel.compact`; a file's buffers)."""
    if ch.values.flags.writeable and ch.flags.flags.writeable:
        return ch
    return dataclasses.replace(
        ch, values=ch.values if ch.values.flags.writeable else ch.values.copy(),
        flags=ch.flags if ch.flags.flags.writeable else np.array(ch.flags, np.uint8))


def _mask_channel(ch: Channel, limit: float
                  ) -> tuple[Channel, int, float, list[tuple[int, int]]]:
    """Mask valid samples of ``ch`` beyond ``limit`` (in place, a piece at a
    time; arrays that cannot be written are copied first, once a sample is
    to be masked).

    Returns the channel (``ch`` or its copy), the count, the largest magnitude
    met and the runs ``(start, end)``.
    """
    n_bad, worst, out = 0, 0.0, []
    for a in range(0, len(ch), SCAN_SAMPLES):
        v = ch.values[a:a + SCAN_SAMPLES]
        f = ch.flags[a:a + SCAN_SAMPLES]
        with np.errstate(invalid="ignore"):
            bad = (f == 0) & ~(np.abs(v) <= limit) & ~np.isnan(v)
        if not bad.any():
            continue
        ch = _writable(ch)
        v = ch.values[a:a + SCAN_SAMPLES]
        f = ch.flags[a:a + SCAN_SAMPLES]
        worst = max(worst, float(np.max(np.abs(v[bad]))))
        n_bad += int(np.count_nonzero(bad))
        v[bad] = np.nan
        f[bad] |= FLAG_ABSURD
        starts, ends = runs(bad)
        for s, e in zip(starts + a, ends + a, strict=True):
            if out and out[-1][1] == s:  # a run across a piece boundary
                out[-1] = (out[-1][0], e)
            else:
                out.append((s, e))
    return ch, n_bad, worst, out


def _reclip(rec: Recording, name: str, ch: Channel) -> None:
    """Clipping hidden by an absurd value (it had set the channel's extreme)."""
    new = [(s, e) for s, e in clip_runs(ch.values, ch.flags) if not ch.flags[s] & FLAG_CLIPPED]
    for s, e in new:
        ch.flags[s:e] |= FLAG_CLIPPED
    if new:
        rail = sorted({float(ch.values[s]) for s, _ in new})
        rec.warn(f"{sum(e - s for s, e in new)} sample(s) clipped at the rail "
                 f"({', '.join(f'{r:g}' for r in rail)} m/s^2) masked", name,
                 ch.t0_s + new[0][0] / ch.rate_hz)


def mask_accel(rec: Recording, limits: Limits) -> None:
    """Mask and name the accelerometer samples beyond their channel's bound."""
    for name, ch in rec.channels.items():
        if name not in limits.accel_mps2:
            continue
        limit, why = limits.accel_mps2[name]
        ch, n_bad, worst, found = _mask_channel(ch, limit)
        if not n_bad:
            continue
        rec.channels[name] = ch
        t_first = ch.t0_s + found[0][0] / ch.rate_hz
        t_last = ch.t0_s + (found[-1][1] - 1) / ch.rate_hz
        rec.warn(f"{n_bad} absurd sample(s) masked (|a| up to {worst:.6g} m/s^2, {why}), "
                 f"{_span_text(rec, t_first, t_last, len(found))}", name, t_first)
        _reclip(rec, name, ch)


def mask_speed(rec: Recording, limits: Limits) -> None:
    """Mask and name vibrator speeds that are negative or beyond the bound."""
    sp = rec.speed
    if sp is None or not sp.rpm.size:
        return
    rpm = sp.rpm if sp.rpm.flags.writeable else sp.rpm.copy()
    limit, why = limits.rpm
    with np.errstate(invalid="ignore"):
        neg = rpm < 0
        high = rpm > limit
    for bad, what in ((high, why),
                      (neg, "negative: taken as errors, since the pickup gives the shaft "
                            "speed, a magnitude, whichever way the eccentric turns")):
        if not bad.any():
            continue
        values = rpm[bad]
        t = sp.t_s[bad]
        starts, _ = runs(bad)
        lo, hi = float(np.min(values)), float(np.max(values))
        kind = "negative" if what is not why else "absurd"
        rec.warn(f"{int(bad.sum())} {kind} speed sample(s) masked ({_range_text(lo, hi, 'rpm')}"
                 f"; {what}), {_span_text(rec, float(t[0]), float(t[-1]), starts.size)}",
                 SPEED_TOPIC, float(t[0]))
        rpm[bad] = np.nan
    if rpm is not sp.rpm:
        rec.speed = dataclasses.replace(sp, rpm=rpm)


def mask_absurd(rec: Recording) -> None:
    """Mask every value of ``rec`` no sensor of its machine can give, with warnings.

    Accelerations are flagged ``FLAG_ABSURD`` (and NaN), as NaN samples are
    flagged ``FLAG_NAN``; speeds become NaN, as invalid pickup samples are.
    """
    limits = limits_for(rec.machine)
    mask_accel(rec, limits)
    mask_speed(rec, limits)
    rec.record("values beyond the sensors' reach masked: "
               + ", ".join(f"{n} |a| > {v[0]:g} m/s^2" for n, v in limits.accel_mps2.items())
               + f", speed < 0 or > {limits.rpm[0]:g} rpm")
