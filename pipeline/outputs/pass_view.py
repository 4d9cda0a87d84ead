"""What the outputs draw of each pass, made as soon as the pass is analysed.

A pass's frame-rate excitation, chassis motion and indicators grow with the
log (for ten hours, about 120 MB of excitation alone); the recording and the
report draw a small part of them: thinned series, the roller animation's
frames, the order lines over the spectrograms, the fit's sweep envelopes.
:func:`pass_view` makes that part in the pass's own job
(:func:`pipeline.batch_file.analyze_file`), and :func:`slim_pass` drops the
rest, so no pass holds its frame-rate arrays to the end of the file. Numpy
only, like :mod:`.viewer_data`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..results.view import PassView
from .viewer_data import column_s, image_widths, order1_motion, overlay_step, thin_minmax

#: Frame rate of the roller animation, and the most frames per file (a lower
#: rate for long logs).
ANIMATION_RATE_HZ = 60.0
MAX_ANIMATION_FRAMES = 40_000
#: The chassis amplitudes drawn: (key, attribute of the chassis motion, scale).
AMPLITUDES = (("drum_x1_mm", "x1_m", 1e3), ("chassis_x_mm", "x_m", 1e3),
              ("chassis_phi_mrad", "phi_rad", 1e3))
#: The indicators drawn: keys of :class:`~pipeline.results.spectral.Indicators`.
INDICATORS = ("cmv", "rmv", "ccv", "liftoff")
#: The tracked speed drawn: (key, multiple of its 1-sigma added to omega).
SPEED_SERIES = (("omega", 0), ("omega_high", 2), ("omega_low", -2))


def animation_rate(total_s: float) -> float:
    """Animation frames per second for ``total_s`` (> 0) seconds of animated passes."""
    return min(ANIMATION_RATE_HZ, MAX_ANIMATION_FRAMES / total_s)


def overlay_columns(spectrograms) -> tuple[float, ...]:
    """Every image column's span (s) the ``spectrograms``' images may have,
    whatever the frequency cut (:func:`~.viewer_data.image_widths`); the
    spectrograms the recording does not draw (fewer than two frames or
    frequencies) are left out, as it leaves them out."""
    out = set()
    for sp in spectrograms:
        if sp.t_s.size < 2 or sp.f_hz.size < 2:
            continue
        out.update(column_s(sp.t_s, n) for n in image_widths(np.shape(sp.psd_db)[0]))
    return tuple(sorted(out))


def _motion(pa, rate_hz: float) -> tuple | None:
    """The pass's order-1 motion at the animation's frames (see :class:`PassView`)."""
    e, c = pa.excitation, pa.chassis
    lo, hi = max(pa.window.t_start_s, e.t_s[0]), min(pa.window.t_end_s, e.t_s[-1])
    t = np.arange(lo, hi, 1.0 / rate_hz)
    if t.size < 2:
        return None
    theta = e.theta_at(t)
    on = np.interp(t, e.t_s, e.vibrating.astype(float)) > 0.5
    x1, x, phi = (np.where(on, order1_motion(c.t_s, a, t, theta), 0.0)
                  for a in (c.x1_m, c.x_m, c.phi_rad))
    return t, x1, x, phi, theta


def _excitation_parts(e, columns: tuple[float, ...]) -> dict:
    """The :class:`PassView` fields made from the excitation ``e`` (None: none)."""
    if e is None:
        return {}
    speed = {} if e.t_s.size == 0 else {
        key: thin_minmax(e.t_s, np.where(e.vibrating, e.omega_rad_s + sign * e.omega_std_rad_s,
                                         np.nan)) for key, sign in SPEED_SERIES}
    frame_s = float(e.t_s[1] - e.t_s[0]) if e.t_s.size > 1 else None
    overlay = {}
    for col in columns:
        step = overlay_step(col, frame_s)
        if step not in overlay:
            sub = np.unique(np.r_[np.arange(0, e.t_s.size, step), e.t_s.size - 1])
            overlay[step] = (e.t_s[sub], e.omega_rad_s[sub], e.vibrating[sub])
    return {"excited": True, "speed": speed, "frame_s": frame_s, "overlay": overlay,
            "omega_max_rad_s": float(np.nanmax(e.omega_rad_s, initial=0.0))}


def pass_view(pa, rate_hz: float, columns: tuple[float, ...] = ()) -> PassView:
    """The :class:`PassView` of an analysed pass (a ``PassAnalysis``).

    Parameters
    ----------
    pa : PassAnalysis
        The pass, with its excitation, chassis motion and indicators.
    rate_hz : float
        The file's animation rate (:func:`animation_rate` of the animated
        passes' total duration, Hz); only used for an animated pass.
    columns : tuple of float
        :func:`overlay_columns` of the file's spectrograms (s).
    """
    c, ind = pa.chassis, pa.indicators
    amplitudes = {} if c is None else {
        key: thin_minmax(c.t_s, np.abs(getattr(c, attr)) * scale)
        for key, attr, scale in AMPLITUDES if getattr(c, attr) is not None}
    indicators = {} if ind is None else {
        key: thin_minmax(ind.t_s, np.asarray(getattr(ind, key), float)) for key in INDICATORS}
    animated = c is not None and pa.excitation is not None
    peak = float(np.nanmax(np.abs(c.x1_m), initial=0.0)) if animated else 0.0
    return PassView(pa.window.index, amplitudes, indicators, animated, peak,
                    _motion(pa, rate_hz) if animated else None, rate_hz,
                    sweeps=pa.sweeps,
                    **_excitation_parts(pa.excitation, columns))


def slim_pass(pa, rate_hz: float, keep: bool = False, columns: tuple[float, ...] = ()):
    """``(pass, view)``: the pass's :class:`PassView` (arguments as for
    :func:`pass_view`), and the pass without its frame-rate excitation,
    chassis motion and indicators (kept when ``keep``).

    No output but the recording and the report read those three, and they
    read only the view, so a long log's passes hold a fraction of their
    analysis to the end.
    """
    view = pass_view(pa, rate_hz, columns)
    return (pa if keep else replace(pa, excitation=None, chassis=None, indicators=None)), view


def file_views(fr) -> list[PassView]:
    """Every pass's :class:`PassView` of ``fr`` (a ``FileResult``): those made
    during the analysis (``fr.views``) when they match its passes, else made
    here from the passes (which then need their excitation, chassis motion
    and indicators) at the animation rate of the passes."""
    if [v.pass_no for v in fr.views] == [p.window.index for p in fr.passes]:
        return list(fr.views)
    total_s = sum(p.window.duration_s for p in fr.passes
                  if p.chassis is not None and p.excitation is not None)
    rate = animation_rate(total_s) if total_s > 0 else ANIMATION_RATE_HZ
    columns = overlay_columns(fr.spectrograms)
    return [pass_view(p, rate, columns) for p in fr.passes]


def file_sweeps(fr) -> list[tuple]:
    """Every pass's sweep envelopes (:attr:`PassView.sweeps`) of ``fr``."""
    return [v.sweeps for v in file_views(fr)]
