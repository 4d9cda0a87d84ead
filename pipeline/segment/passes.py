"""Split a recording into passes: by markers, else by the speed, else by drum energy."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..recording import PassMarker, PassWindow, Recording
from .energy import rms_envelope, speed_proxy
from .profile import (
    ProfileSettings,
    drop_dropouts,
    on_intervals,
    operating_level,
    pass_profile,
    samples_in,
)

#: Thresholds on the speed pickup (rpm); see :class:`ProfileSettings`.
SPEED_SETTINGS = ProfileSettings()
#: On the drum-energy speed proxy: the envelope is smoothed over 0.5 s and
#: carries the drum-soil resonance, so the band is wider and must hold longer.
ENERGY_SETTINGS = ProfileSettings(band_frac=0.04, hold_s=1.0, edge_frac=0.01,
                                  tight_band_min_frac=0.01)
#: Idle kept before the run-up and after the run-down of a pass found without
#: markers (s): the window then means the same as a marked one, whose markers
#: bracket the vibration, and the tracker sees the speed leave rest.
PASS_MARGIN_S = 0.5
#: Least operating speed that counts as vibration (rpm): a dead pickup reads ~0.
MIN_OPERATING_RPM = 60.0
#: The file's operating level is the highest level held this long (s).
SUSTAIN_S = 2.0
#: Least finite pickup samples for the speed to be used at all.
MIN_SPEED_SAMPLES = 10


@dataclass(frozen=True)
class _Level:
    """A speed-like series of finite samples and what the file's idle looks like."""

    t_s: np.ndarray
    x: np.ndarray
    on_level: float
    off_level: float
    idle_level: float
    idle_edge: float  # least level clearly above idle
    settings: ProfileSettings
    source: str  # "speed" or "energy"


def file_end_s(recording: Recording) -> float:
    """End of the usable data: the file's end, or where a cut-short file stops being complete."""
    end = recording.t_end_s
    if recording.complete_until_s is not None:
        end = min(end, float(recording.complete_until_s))
    return float(end)


def _idle(x: np.ndarray, off_level: float) -> tuple[float, float]:
    quiet = x[x < off_level]
    if quiet.size == 0:
        return 0.0, 0.0
    med = float(np.median(quiet))
    return med, float(1.4826 * np.median(np.abs(quiet - med)))


def _speed_level(recording: Recording, t_end: float) -> _Level | None:
    sp = recording.speed
    if sp is None:
        return None
    ok = np.isfinite(sp.rpm) & (sp.t_s <= t_end)
    if np.count_nonzero(ok) < MIN_SPEED_SAMPLES:
        return None
    t, x = sp.t_s[ok].astype(float), sp.rpm[ok].astype(float)
    op = operating_level(x, samples_in(t, SUSTAIN_S))
    if not op >= MIN_OPERATING_RPM:
        return None
    s = SPEED_SETTINGS
    idle, noise = _idle(x, s.off_frac * op)
    floor = max(idle + 5.0 * noise, 0.02 * op)
    keep = drop_dropouts(t, x, floor, floor, s.merge_off_s)
    t, x = t[keep], x[keep]
    return _Level(t, x, s.on_frac * op, s.off_frac * op, idle, idle + 5.0 * noise, s, "speed")


def _energy_level(recording: Recording, t_end: float) -> _Level | None:
    ch = recording.channels.get("drum_accel")
    if ch is None or not ch.valid.any():
        return None
    t, rms = rms_envelope(ch)
    proxy, idle, edge = speed_proxy(rms)
    ok = np.isfinite(proxy) & (t <= t_end)
    if np.count_nonzero(ok) < MIN_SPEED_SAMPLES:
        return None
    t, x = t[ok], proxy[ok]
    op = operating_level(x, samples_in(t, SUSTAIN_S))
    if not op > 4.0 * edge:
        return None
    s = ENERGY_SETTINGS
    return _Level(t, x, max(s.on_frac * op, 2.0 * edge), max(s.off_frac * op, edge), idle, edge,
                  s, "energy")


def _source_note(level: _Level) -> str:
    return ("sub-windows from the speed pickup" if level.source == "speed"
            else "sub-windows from the drum-acceleration RMS envelope (no usable speed)")


def _from_level(level: _Level, t_end: float, found_by: str) -> list[PassWindow]:
    t, x = level.t_s, level.x
    ivs = on_intervals(t, x, level.on_level, level.off_level, level.settings)
    found = []
    for k, iv in enumerate(ivs):
        t_lo = 0.0 if k == 0 else float(t[ivs[k - 1].i_off])
        t_hi = t_end if k == len(ivs) - 1 else float(t[ivs[k + 1].i_on])
        prof = pass_profile(t, x, iv.i_on, iv.i_off, level.idle_level, level.idle_edge,
                            level.settings, t_lo, t_hi)
        if prof is not None:
            found.append((iv, prof))
    out = []
    for k, (iv, prof) in enumerate(found):
        # Pad like the markers do, but never past the file or halfway to a neighbour.
        lo = 0.0 if k == 0 else 0.5 * (found[k - 1][1].t_fall_s + prof.t_rise_s)
        hi = t_end if k == len(found) - 1 else 0.5 * (prof.t_fall_s + found[k + 1][1].t_rise_s)
        t0 = max(prof.t_rise_s - PASS_MARGIN_S, lo)
        t1 = min(prof.t_fall_s + PASS_MARGIN_S, hi, t_end)
        notes = [_source_note(level), *prof.notes]
        cut_end = iv.open_end or prof.t_fall_s >= t_end
        if iv.open_start:
            notes.append("incomplete: vibration already on at the start of the file")
        if cut_end:
            notes.append(f"incomplete: the data end inside the pass at t={t_end:.3f} s")
        out.append(PassWindow(len(out) + 1, t0, t1, prof.run_up, prof.steady, prof.run_down,
                              bool(iv.open_start or cut_end), found_by, tuple(notes)))
    return out


def marker_problems(markers: list[PassMarker]) -> list[str]:
    """What keeps the markers from pairing up as start, end, start, end, ...

    A lost marker (a corrupt chunk, a logger restart) shifts every pairing after
    it; an end marker left open by the file's end is not a problem (the pass is
    incomplete, as the speed shows too).
    """
    problems = []
    expect = "start"
    for m in sorted(markers, key=lambda m: (m.t_s, m.event != "end")):
        if m.event not in ("start", "end"):
            continue
        if m.event != expect:
            problems.append(f"{m.event} marker of pass {m.pass_no} at t={m.t_s:.3f} s "
                            f"where a {expect} marker was due")
        expect = "end" if m.event == "start" else "start"
    return problems


def _marker_windows(markers: list[PassMarker], t_end: float
                    ) -> list[tuple[float, float, bool, list[str]]]:
    """(start, end, incomplete, notes) per marked pass, in time order.

    Pairs are made in time order, not by the markers' pass numbers (a logger
    may restart its count); a number that differs from the index is noted.
    """
    out: list[tuple[float, float, bool, list[str]]] = []
    cur: PassMarker | None = None
    for m in sorted(markers, key=lambda m: (m.t_s, m.event != "end")):
        if m.event == "start":
            if cur is not None:
                out.append((cur.t_s, m.t_s, True,
                            [f"incomplete: start marker of pass {cur.pass_no} has no end "
                             f"marker; closed at the next start (t={m.t_s:.3f} s)"]))
            cur = m
        elif m.event == "end":
            if cur is not None:
                notes = [] if m.pass_no == cur.pass_no else [
                    f"markers: start of pass {cur.pass_no} closed by end of pass {m.pass_no}"]
                if cur.pass_no != len(out) + 1:
                    notes.append(f"markers: pass number {cur.pass_no} in the log")
                out.append((cur.t_s, m.t_s, False, notes))
                cur = None
            elif not out:
                out.append((0.0, m.t_s, True, [f"incomplete: end marker of pass {m.pass_no} "
                                               "without a start; the pass began before the file"]))
            else:
                out[-1][3].append(f"markers: extra end marker of pass {m.pass_no} at "
                                  f"t={m.t_s:.3f} s ignored")
    if cur is not None:
        out.append((cur.t_s, t_end, True, [f"incomplete: start marker of pass {cur.pass_no} "
                                           + _OPEN_END]))
    final = []
    for t0, t1, inc, notes in out:
        if t1 > t_end:
            notes.append(f"incomplete: the data end inside the pass at t={t_end:.3f} s")
            t1, inc = t_end, True
        if t1 > t0:
            final.append((t0, t1, inc, notes))
    return final


#: Idle time after the vibration stops that makes a pass complete (s).
MIN_IDLE_AFTER_S = 0.5
_OPEN_END = "has no end marker before the end of the data"


def _open_end_note(notes) -> bool:
    return any(_OPEN_END in n for n in notes)


def _stopped_before(prof, t_end: float) -> bool:
    return prof.run_down is not None and prof.t_fall_s <= t_end - MIN_IDLE_AFTER_S


def _from_markers(recording: Recording, level: _Level | None, t_end: float) -> list[PassWindow]:
    out = []
    for t0, t1, inc, notes in _marker_windows(recording.pass_markers, t_end):
        sub = (None, None, None)
        if level is None:
            notes.append("run_up, steady, run_down: missing, no speed and no drum energy")
        else:
            t, x = level.t_s, level.x
            i0, i1 = np.searchsorted(t, [t0, t1])
            ivs = on_intervals(t[i0:i1], x[i0:i1], level.on_level, level.off_level,
                               level.settings)
            prof = None
            if ivs:
                prof = pass_profile(t, x, i0 + ivs[0].i_on, i0 + ivs[-1].i_off,
                                    level.idle_level, level.idle_edge, level.settings,
                                    t0, t1)
            if prof is None:
                notes.append("run_up, steady, run_down: missing, no vibration in the "
                             "marked window")
            else:
                sub = (prof.run_up, prof.steady, prof.run_down)
                notes[:0] = [_source_note(level), *prof.notes]
                if inc and _open_end_note(notes) and _stopped_before(prof, t1):
                    # the logger left the last pass open, but its vibration ran
                    # down and stopped inside the data: the whole pass is here
                    notes = [n for n in notes if not _open_end_note([n])]
                    notes.append(f"markers: no end marker; the pass closed at the end of the "
                                 f"data, its vibration having stopped at t="
                                 f"{prof.t_fall_s:.3f} s")
                    inc = False
                if len(ivs) > 1:
                    notes.append(f"vibration stopped and restarted {len(ivs) - 1} time(s) "
                                 "inside the marked window")
        out.append(PassWindow(len(out) + 1, float(t0), float(t1), *sub, incomplete=inc,
                              found_by="markers", notes=tuple(notes)))
    return out


def split_passes(recording: Recording) -> list[PassWindow]:
    """The passes of a recording, in time order, with their sub-windows.

    From the pass markers when the log has them; otherwise from the vibrator
    speed (vibration on above 15 % of the file's operating speed, off below
    8 %); otherwise from the drum-acceleration energy. Run-up, steady and
    run-down come from the speed (else the energy) inside each pass; a missing
    one is None and said in the pass's notes.

    Parameters
    ----------
    recording : Recording

    Times from the pickup are as it logged them, so the sub-windows trail the
    shaft by the pickup's lag (tens of ms; the tracker estimates it). Without
    markers a pass window is the vibration padded by ``PASS_MARGIN_S``.

    Returns
    -------
    list of PassWindow
        1-based ``index``; ``incomplete`` when the data end inside the pass
        (file end or ``recording.complete_until_s``) or a marker pair is broken;
        ``found_by`` is ``"markers"``, ``"speed"`` or ``"energy"``. Markers
        that do not pair up (see :func:`marker_problems`) are set aside for the
        vibration, with a note.
    """
    t_end = file_end_s(recording)
    speed = _speed_level(recording, t_end)
    problems = marker_problems(recording.pass_markers)
    if recording.pass_markers and not problems:
        return _from_markers(recording, speed or _energy_level(recording, t_end), t_end)
    if problems:
        # Broken pairs would lose or merge passes: the vibration itself decides.
        found = _from_vibration(recording, speed, t_end)
        if found:
            note = f"pass markers do not pair up ({problems[0]}); passes from the vibration"
            return [replace(p, notes=(note, *p.notes)) for p in found]
        return _from_markers(recording, speed or _energy_level(recording, t_end), t_end)
    return _from_vibration(recording, speed, t_end)


def _from_vibration(recording: Recording, speed: _Level | None, t_end: float
                    ) -> list[PassWindow]:
    """Passes from the speed pickup, completed by the drum energy where it is dead."""
    energy = _energy_level(recording, t_end)
    by_energy = [] if energy is None else _from_level(energy, t_end, "energy")
    if speed is None:
        return by_energy
    passes = _from_level(speed, t_end, "speed")
    if not passes:
        note = "the speed pickup shows no vibration; passes from the drum energy"
        return [replace(p, notes=(note, *p.notes)) for p in by_energy]
    # A pass the pickup missed altogether (dead for a while) still shows in the drum.
    extra = [replace(p, notes=("the speed pickup has no samples here; pass from the drum "
                               "energy", *p.notes))
             for p in by_energy if _in_speed_gap(p, passes, speed.t_s)]
    if not extra:
        return passes
    merged = sorted(passes + extra, key=lambda p: p.t_start_s)
    return [replace(p, index=k) for k, p in enumerate(merged, start=1)]


def _in_speed_gap(p: PassWindow, passes: list[PassWindow], t_speed: np.ndarray) -> bool:
    """No speed pass overlaps ``p`` and the pickup has no sample in its steady part."""
    if any(q.t_start_s < p.t_end_s and p.t_start_s < q.t_end_s for q in passes):
        return False
    a, b = p.steady if p.steady is not None else (p.t_start_s, p.t_end_s)
    i0, i1 = np.searchsorted(t_speed, [a, b])
    return i1 == i0
