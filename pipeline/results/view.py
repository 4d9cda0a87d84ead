"""What the Rerun recording and the report draw of one analysed pass.

The per-pass job reduces a pass's frame-rate arrays to this view as soon as
the pass is analysed (:func:`pipeline.outputs.pass_view.slim_pass`), so that
what a file holds stays bounded by what is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PassView:
    """What the recording and the report draw of one analysed pass.

    Attributes
    ----------
    pass_no : int
        The pass's window index.
    amplitudes, indicators : dict of str -> (t_s, values)
        Each series thinned (:func:`pipeline.outputs.viewer_data.thin_minmax`); keys from
        ``AMPLITUDES`` (those the chassis motion has) and ``INDICATORS``
        (none without indicators).
    animated : bool
        The pass has chassis motion and excitation: it counts in the
        animation's duration and exaggeration.
    peak_x1_m : float
        Largest order-1 drum amplitude of the pass (m; NaN frames ignored; 0
        without chassis motion).
    motion : tuple of ndarray or None
        ``(t_s, x1_m, x_m, phi_rad, theta_rad)`` at the animation's frames
        (``rate_hz``); None when not animated or too short a span.
    rate_hz : float
        The animation's frame rate the motion was sampled at (Hz).
    excited : bool
        The pass has a tracked excitation (the fields below are empty without).
    speed : dict of str -> (t_s, omega_rad_s)
        The tracked speed and its 2-sigma band (keys from ``SPEED_SERIES``),
        NaN where the vibration is off, thinned.
    omega_max_rad_s : float
        Highest tracked speed of the pass (rad/s; 0 without).
    frame_s : float or None
        The excitation's frame step (s); None for a single frame.
    overlay : dict of int -> (t_s, omega_rad_s, vibrating)
        The excitation's frames every ``step`` frames (and its last), for
        each step an order line over a spectrogram image may take
        (:func:`pipeline.outputs.viewer_data.overlay_step`, for every image width the
        file's spectrograms may have).
    sweeps : tuple of SweepEnvelopes
        The fit's comparison (:func:`pipeline.fit.compared_envelopes`).
    """

    pass_no: int
    amplitudes: dict
    indicators: dict
    animated: bool
    peak_x1_m: float
    motion: tuple | None
    rate_hz: float
    excited: bool = False
    speed: dict | None = None
    omega_max_rad_s: float = 0.0
    frame_s: float | None = None
    overlay: dict | None = None
    sweeps: tuple = ()
