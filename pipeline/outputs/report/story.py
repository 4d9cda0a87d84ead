"""A file's story and its advice in the report: lane by lane, one
recommendation per pass.

The compaction of a lane is the curve of its own passes (:mod:`.lanes`): a
lane change is never read as the soil softening. Each pass gets one
recommendation that joins the compaction call (another pass, or levelled
off) with the contact and speed rules of :mod:`pipeline.fit.advice` (a drum
that lifts off rolls on at a lower amplitude). A pass without ``k1`` says
what the data still give: a lower bound where its sweep stayed below the
resonance, and its stiffness track's level with the interval.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ...fit.compaction import compaction_curve
from ...results.file import FileResult, PassAnalysis
from ..lanes import lane_groups
from ..units import number
from ..warning_lines import pass_ranges

Row = Mapping[str, object]


def lane_name(lane: int | None, passes: Sequence[int]) -> str:
    """``lane 2 (passes 4–6)``, or ``passes 1–9 in file order`` without lanes."""
    if lane is None:
        return f"passes {pass_ranges(passes)} in file order"
    return f"lane {lane} (pass{'es' if len(passes) > 1 else ''} {pass_ranges(passes)})"


def track_level(p: PassAnalysis) -> tuple[float, float, float] | None:
    """The stiffness track's median and the medians of its 95 % ends (N/m), or None."""
    tr = p.result.track
    if tr is None:
        return None
    have = np.isfinite(tr.k1_n_per_m)
    if np.count_nonzero(have) < 10:
        return None
    return tuple(float(np.median(a[have])) for a in  # type: ignore[return-value]
                 (tr.k1_n_per_m, tr.k1_low_n_per_m, tr.k1_high_n_per_m))


def no_k1_words(p: PassAnalysis) -> str:
    """What a pass without ``k1`` still tells, in words (empty: nothing)."""
    row = p.result.row
    parts = []
    bound = number(row.get("k1_stiffer_than_n_per_m"))
    if math.isfinite(bound):
        f_max = number(row.get("omega_max_rad_s")) / (2 * math.pi)
        parts.append(f"the soil is stiffer than {bound / 1e6:.0f} MN/m (the sweep, to "
                     f"{f_max:.1f} Hz, stayed below the drum-soil resonance), a lower bound "
                     "and good news for compaction")
    level = track_level(p)
    if level is not None:
        k, lo, hi = (v / 1e6 for v in level)
        parts.append(f"its stiffness track reads {k:.1f} MN/m (95 %: {lo:.1f} to {hi:.1f}) "
                     "along the pass, track evidence and not the pass's k1")
    return "; ".join(parts)


def _curves(fr: FileResult, lanes) -> dict[int, tuple[object, bool]]:
    """Per pass number: its lane's compaction curve and whether it is the
    lane's last pass with a k1."""
    out: dict[int, tuple[object, bool]] = {}
    by_no = {p.result.pass_no: p for p in fr.passes}
    for _, numbers in lane_groups(lanes, [p.result.pass_no for p in fr.passes]):
        curve = compaction_curve([by_no[n].result for n in numbers])
        last = int(curve.pass_no[-1]) if curve.pass_no.size else None
        for n in numbers:
            out[n] = (curve, n == last)
    return out


def _gain(curve, n: int) -> str:
    idx = np.flatnonzero(curve.pass_no == n)
    if not idx.size or idx[0] == 0:
        return "first pass of its lane with a k1" if idx.size else ""
    i = int(idx[0])
    return (f"{curve.gain_pct[i]:+.0f} % over pass {int(curve.pass_no[i - 1])} "
            f"(95 %: {curve.gain_low_pct[i]:+.0f} to {curve.gain_high_pct[i]:+.0f} %)")


#: The lift-off action of :mod:`pipeline.fit.advice`, one action with a ``;`` inside.
_LIFT_ACTION = ("the drum lifts off: do not raise the speed; lower the amplitude "
                "(eccentric moment) instead")
#: The one lift-off recommendation of a pass that rolls on (or is the lane's last).
LIFT_WORDS = "the drum lifts off: lower the amplitude (eccentric moment), do not raise the speed"


def _actions(row: Row) -> list[str]:
    """The speed and contact actions of the row's advice (:mod:`pipeline.fit.advice`;
    its ``running at ...`` part only describes the operating point)."""
    text = row.get("advice")
    if not isinstance(text, str) or not text:
        return []
    text = text.replace(_LIFT_ACTION, LIFT_WORDS)
    return [a for a in text.split("; ")
            if not a.startswith("running at ") and a != "post-resonant as advised"]


def _last_call(curve, lifting: bool) -> str:
    """The compaction call of a lane's last pass, joined with its lift-off."""
    call = str(getattr(curve, "message", ""))
    if not lifting:
        return call
    gain, sep, _ = call.partition(" %): ")  # "pass 4 added ... (95 %: a to b %): verdict"
    if sep and not curve.plateau:
        return (f"{gain} %): another pass is worthwhile, at a lower amplitude: the drum lifts "
                "off at this one (do not raise the speed)")
    return f"{call}; {LIFT_WORDS}" + (" if rolling on" if curve.plateau else "")


def pass_recommendation(p: PassAnalysis, curve, last: bool, after: int | None = None) -> str:
    """One recommendation for the pass (see the module notes); ``after``: the
    lane's next pass, if any."""
    r = p.result
    row = r.row
    actions = _actions(row)
    lifting = r.status == "loss_of_contact" or any("lifts off" in a for a in actions)
    if not math.isfinite(number(row.get("k1_n_per_m"))):
        still = no_k1_words(p)
        if r.status == "loss_of_contact":
            return ("the drum lifts off: lower the amplitude (eccentric moment) before the "
                    "next pass; no k1 to judge the gain" + (f"; {still}" if still else ""))
        if math.isfinite(number(row.get("k1_stiffer_than_n_per_m"))):
            return f"{still}; a sweep to a higher frequency would measure the pass's k1"
        return (f"no k1 ({r.status}): {r.message or 'see the table'}"
                + (f"; {still}" if still else ""))
    if r.status != "ok":
        return (f"{r.status}: {r.message or 'see the table'}; its k1 is not used to judge the "
                "gain" + (f"; {'; '.join(actions)}" if actions else ""))
    gain = _gain(curve, r.pass_no)
    if last:
        rest = [a for a in actions if "lifts off" not in a]
        return _last_call(curve, lifting) + (f"; {'; '.join(rest)}" if rest else "")
    then = f"rolled again in pass {after}" if after is not None else "a later pass followed"
    head = f"{gain}; {then}" if gain else then
    if lifting:
        head += f"; {LIFT_WORDS}"
    rest = [a for a in actions if "lifts off" not in a]
    return head + (f"; {'; '.join(rest)}" if rest else "")


def advice_lines(fr: FileResult, lanes=None) -> list[str]:
    """One recommendation per pass, lane by lane (file order without lanes)."""
    curves = _curves(fr, lanes)
    by_no = {p.result.pass_no: p for p in fr.passes}
    lines = []
    for lane, numbers in lane_groups(lanes, [p.result.pass_no for p in fr.passes]):
        where = f" (lane {lane})" if lane is not None else ""
        for i, n in enumerate(numbers):
            curve, last = curves[n]
            after = numbers[i + 1] if i + 1 < len(numbers) else None
            lines.append(f"pass {n}{where}: "
                         f"{pass_recommendation(by_no[n], curve, last, after)}")
    return lines


def story_lanes(fr: FileResult, rows: Sequence[Row], lanes) -> str:
    """The k1 sentence of the story: per lane first to last, or in file order."""
    k1 = {int(number(r.get("pass"))): number(r.get("k1_n_per_m")) for r in rows
          if r.get("status") == "ok"}
    parts = []
    for lane, numbers in lane_groups(lanes, [int(number(r.get("pass"))) for r in rows]):
        ok = [(n, k1[n]) for n in numbers if n in k1 and math.isfinite(k1[n])]
        if len(ok) >= 2:
            parts.append(f"{lane_name(lane, numbers)}: k1 {ok[0][1] / 1e6:.1f} → "
                         f"{ok[-1][1] / 1e6:.1f} MN/m (pass {ok[0][0]} → {ok[-1][0]})")
        elif ok:
            parts.append(f"{lane_name(lane, numbers)}: k1 {ok[0][1] / 1e6:.1f} MN/m "
                         f"(pass {ok[0][0]})")
    if not parts:
        return ""
    if lanes is None:
        note = (" (no position in the log: which passes share a lane is unknown)"
                if len(rows) > 1 else "")
        return f" {parts[0][0].upper()}{parts[0][1:]}{note}."
    n_lanes = len({x for x in lanes if x is not None})
    return (f" {n_lanes} lane{'s' if n_lanes != 1 else ''} by the drum's GNSS track; "
            + "; ".join(parts) + ".")
