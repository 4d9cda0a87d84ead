"""Where the drum keeps contact with the soil, judged where it bears on the fit,
and the operating mode in the words of the literature.

The linear model fails wherever the drum leaves the soil, and the resonance
crossing of a sweep carries the largest amplitudes of the pass: a drum can
jump there and nowhere else. So contact is judged over the fit's own windows
(the run-up and run-down) as well as over steady operation, from the
spectral stage's lift-off frames (:mod:`pipeline.spectral.indicators`, which
leaves out frames whose drum samples hit the sensor's rail: clipping is a
sensor's limit, not a jump). Where more than ``MAX_LIFTOFF_FRACTION`` of a
window's frames could not be judged (clipped, or orders unresolved or folded
onto) and no lift-off was found, the judgement says so (``not_judged``): the
pass keeps the status its fit earns, never silently on a check not made.

Operating modes (Adam and Kopf 2004; Anderegg and Kaufmann 2004), from the
drum's orders in the lifted frames:

- ``continuous_contact``: no lift-off;
- ``partial_uplift``: the drum leaves the soil once per cycle, the contact
  force is periodic at the excitation (no half order);
- ``double_jump``: the drum lands every other cycle, the half order (RMV)
  stands out;
- ``chaotic``: the half order itself fluctuates strongly from frame to frame.

Rocking of the drum about the travel axis needs a second drum accelerometer
(one at each end of the axle) and is not observable with the contract's
sensors; the mode says so rather than guess.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Lift-off frames above this fraction of a window mean the linear model fails
#: there (the 5 % steady rule, and the same over the sweep windows).
MAX_LIFTOFF_FRACTION = 0.05
#: RMV (300 A0.5/A1) above which lifted frames count as double jump: a drum
#: landing every other cycle has its contact force's half order comparable to
#: its first (Adam and Kopf), ``A0.5 / A1`` of several tenths.
DOUBLE_JUMP_RMV = 60.0
#: Coefficient of variation of RMV over the lifted frames above which the
#: motion is called chaotic (no stable period).
CHAOTIC_RMV_CV = 0.5
#: Operating modes in which no ``k1_contact`` is given, with their words: the
#: drum landing every other cycle (or without period) is a motion the order-1
#: envelope of the unilateral model does not pin down; on the held-out contact
#: batch (tests/physics/test_k1_contact_held_out.py) none of its 3 values was
#: covered (-24 to -77 %), as on the outside logs (-40 and -60 %).
NO_CONTACT_K1_MODES = {"double_jump": "double jump", "chaotic": "chaotic motion"}
#: Median RMV over the lifted frames from which no ``k1_contact`` is given
#: either: the half order of a drum beginning to land every other cycle (far
#: below the double jump's 60). Set on the held-out contact batch (covered
#: values at 0.1-0.2, the three misses of partial uplift at 17-24, -49 to
#: -127 %); judged on the robustness batch (tests/physics/test_k1_honesty.py).
MAX_CONTACT_K1_RMV = 10.0
NOT_OBSERVABLE = "rocking about the travel axis is not observable with one drum sensor"


@dataclass(frozen=True)
class ContactJudgement:
    """Contact over one pass.

    Attributes
    ----------
    steady_fraction, sweep_fraction : float
        Lifted share of the steady frames and of the sweep (fit) frames.
    first_s : float or None
        First lifted frame of the pass (s).
    lost : bool
        Either fraction above ``MAX_LIFTOFF_FRACTION``.
    mode : str
        The operating mode (module notes).
    where : str
        ``steady operation``, ``the resonance crossing`` or both, in words.
    not_judged : str
        ``contact not judged: ...`` when no lift-off was found but too much of
        a window could not be judged (which share, and why); else empty.
    rmv_lifted : float
        Median RMV (300 A0.5/A1) over the lifted frames.
    """

    steady_fraction: float
    sweep_fraction: float
    first_s: float | None
    lost: bool
    mode: str
    where: str
    not_judged: str = ""
    #: median RMV over the lifted frames (NaN without): the half order the
    #: contact force carries where the drum is in the air
    rmv_lifted: float = float("nan")


def _within(t: np.ndarray, spans) -> np.ndarray:
    sel = np.zeros(t.size, bool)
    for span in spans:
        if span is not None:
            sel |= (t >= span[0]) & (t < span[1])
    return sel


def _rmv_lifted(lift: np.ndarray, rmv: np.ndarray) -> float:
    r = rmv[lift & np.isfinite(rmv)]
    return float(np.median(r)) if r.size else float("nan")


def _mode(lift: np.ndarray, rmv: np.ndarray) -> str:
    if not lift.any():
        return "continuous_contact"
    r = rmv[lift & np.isfinite(rmv)]
    if r.size == 0:
        return "partial_uplift"
    med = float(np.median(r))
    if med >= DOUBLE_JUMP_RMV:
        cv = float(np.std(r) / med) if med > 0 else 0.0
        return "chaotic" if cv > CHAOTIC_RMV_CV else "double_jump"
    return "partial_uplift"


def judge_contact(indicators, steady, sweeps, omega_rad_s=None,
                  omega_min_rad_s: float = 0.0) -> ContactJudgement:
    """Contact in steady operation and in the sweep windows of a pass.

    In the sweeps only frames at ``omega >= omega_min_rad_s`` are judged: a
    lightly damped drum rings at its natural frequency after a fast crossing,
    which reads as order ``omega_n3 / omega`` (1.5 at two thirds of it) though
    it is linear motion, and below the resonance the eccentric force cannot
    lift the drum anyway.

    Parameters
    ----------
    indicators : pipeline.results.spectral.Indicators or None
        Per-frame lift-off and RMV.
    steady : (float, float) or None
        The steady sub-window (s).
    sweeps : list of (float, float)
        The fit's run-up and run-down windows (s).
    omega_rad_s : ndarray, optional
        Excitation frequency at the indicator frames (rad/s).
    omega_min_rad_s : float
        Lowest frequency judged in the sweeps (rad/s).
    """
    if indicators is None:
        return ContactJudgement(0.0, 0.0, None, False, "continuous_contact", "")
    t = np.asarray(indicators.t_s)
    lo = np.asarray(indicators.liftoff, bool)
    judged = np.isfinite(np.asarray(indicators.cmv))  # frames the indicator could judge
    st = _within(t, [steady]) & judged
    sw = _within(t, sweeps) & judged
    if omega_rad_s is not None:
        sw &= np.asarray(omega_rad_s) >= omega_min_rad_s
    f_st = float(lo[st].mean()) if st.any() else 0.0
    f_sw = float(lo[sw].mean()) if sw.any() else 0.0
    first = indicators.liftoff_first_s
    if first is None and lo.any():
        first = float(t[lo][0])
    lost = f_st > MAX_LIFTOFF_FRACTION or f_sw > MAX_LIFTOFF_FRACTION
    where = " and ".join(w for w, f in (("steady operation", f_st), ("the sweeps", f_sw))
                         if f > MAX_LIFTOFF_FRACTION)
    mode = _mode(lo & (st | sw), np.asarray(indicators.rmv, float))
    rmv_lifted = _rmv_lifted(lo & (st | sw), np.asarray(indicators.rmv, float))
    if lost:
        lifted = lo & (st | sw)
        first = float(t[lifted][0]) if lifted.any() else first
    unjudged = "" if lost else _not_judged(indicators, t, judged, steady, sweeps,
                                           None if omega_rad_s is None else
                                           np.asarray(omega_rad_s) >= omega_min_rad_s)
    return ContactJudgement(f_st, f_sw, None if first is None else float(first), lost, mode,
                            where, unjudged, rmv_lifted)


def _not_judged(indicators, t, judged, steady, sweeps, fast) -> str:
    """``contact not judged: ...`` when more than ``MAX_LIFTOFF_FRACTION`` of
    the steady or of the sweep frames were left out for clipping or judged on
    a part of the orders only; empty otherwise."""
    n = t.size
    clipped = np.asarray(getattr(indicators, "clipped", np.zeros(n, bool)), bool)
    partial = np.asarray(getattr(indicators, "partial", np.zeros(n, bool)), bool)
    if clipped.size != n or partial.size != n or not (clipped.any() or partial.any()):
        return ""
    base = judged | clipped
    out, why = [], set()
    for name, sel in (("steady", _within(t, [steady])),
                      ("sweep", _within(t, sweeps) & (True if fast is None else fast))):
        b = sel & base
        if not b.any():
            continue
        c, p = clipped & b, partial & judged & b
        share = float(np.count_nonzero(c | p) / np.count_nonzero(b))
        if share > MAX_LIFTOFF_FRACTION:
            out.append(f"{100 * share:.0f} % of the {name} frames")
            why |= ({"clipped"} if c.any() else set()) | ({"orders"} if p.any() else set())
    if not out:
        return ""
    reasons = []
    if "clipped" in why:
        reasons.append("clipped drum samples in their order kernel")
    if "orders" in why:
        reasons.append("judged on part of the orders only: " + (
            getattr(indicators, "partial_why", "") or "orders unresolved or folded onto"))
    return (f"contact not judged in {' and '.join(out)} ({', and '.join(reasons)}): lift-off "
            "there would go unseen, so the status stands on the fit alone")


def contact_message(judgement: ContactJudgement, iso) -> str:
    """The ``loss_of_contact`` message: when, where and how much of the time."""
    when = "" if judgement.first_s is None else (
        f" from t={judgement.first_s:.3f} s ({iso(judgement.first_s)})")
    parts = []
    if judgement.steady_fraction > MAX_LIFTOFF_FRACTION:
        parts.append(f"{100 * judgement.steady_fraction:.0f} % of the steady frames")
    if judgement.sweep_fraction > MAX_LIFTOFF_FRACTION:
        parts.append(f"{100 * judgement.sweep_fraction:.0f} % of the sweep frames")
    return (f"the drum loses contact with the soil{when} ({judgement.mode.replace('_', ' ')}; "
            f"lift-off cycles in {' and '.join(parts)}): the linear model does not apply; "
            f"{NOT_OBSERVABLE}")
