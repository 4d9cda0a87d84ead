"""The amplitude setting in force as read: checked, ordered, bad entries named.

Contract v3's ``/vibrator/amplitude`` (one ``roller.AmplitudeSetting`` at each
change, and at least one per pass) or a CSV ``m0r_kgm`` column (a value
where the setting changed, empty elsewhere) become ``Recording.amplitude``:
each entry holds from its time (seconds from time zero) until the next.

What a logger gets wrong, and what is done, with one warning each naming the
file, the channel and the first time concerned, keeping every good entry:

- a moment that is not a finite number or not > 0 (a zero default, a null):
  left out;
- entries timed far outside the file's data (a zero or broken stamp): left
  out, as pass events are;
- entries out of time order: sorted.

Repeated identical entries (a logger repeating the setting in force) are kept
as they are: they change nothing.
"""

from __future__ import annotations

import numpy as np

from ..recording import AmplitudeSeries, Recording

#: Entries timed this far outside the file's data are not believed (s), as
#: for speed samples and pass events.
STRAY_S = 60.0
#: Bad entries listed by value and time in a warning (the count names the rest).
LISTED = 3


def checked_amplitude(t_s: np.ndarray, m0r_kgm: np.ndarray, rec: Recording, channel: str,
                      end_s: float | None = None) -> AmplitudeSeries | None:
    """The good entries in time order, the bad ones named in warnings.

    Parameters
    ----------
    t_s : ndarray
        Times of the entries, seconds from the recording's time zero.
    m0r_kgm : ndarray
        Eccentric moment of each entry (kg m); NaN where the log gave none.
    rec : Recording
        Receives the warnings.
    channel : str
        The topic or column, for the warnings.
    end_s : float, optional
        End of the file's data (s); entries more than :data:`STRAY_S` before
        time zero or after it are left out. None: no such check.

    Returns
    -------
    AmplitudeSeries or None
        None when no entry is left.
    """
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(m0r_kgm, dtype=np.float64)
    bad = ~(np.isfinite(v) & (v > 0))
    if bad.any():
        rec.warn(f"{int(bad.sum())} amplitude setting(s) with a moment not a finite number "
                 f"> 0 left out ({_listed(t[bad], v[bad])}); the settings beside kept",
                 channel, float(t[bad][0]))
    if end_s is not None:
        stray = ~bad & ((t < -STRAY_S) | (t > end_s + STRAY_S))
        if stray.any():
            rec.warn(f"{int(stray.sum())} amplitude setting(s) timed more than {STRAY_S:g} s "
                     f"outside the file's data (0 to {end_s:.3f} s) left out "
                     f"({_listed(t[stray], v[stray])})", channel, float(t[stray][0]))
        bad |= stray
    t, v = t[~bad], v[~bad]
    if not t.size:
        return None
    back = np.diff(t) < 0
    if back.any():
        rec.warn(f"{int(back.sum())} amplitude setting(s) out of time order; sorted", channel,
                 float(t[1:][back][0]))
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
    return AmplitudeSeries(t, v)


def _listed(t_s: np.ndarray, m0r_kgm: np.ndarray) -> str:
    """``m0r_kgm = 0.0 at t=1.250 s, ...`` for the first :data:`LISTED` entries."""
    parts = [f"{float(v)!r} at t={float(t):.3f} s" for t, v in
             zip(t_s[:LISTED], m0r_kgm[:LISTED], strict=True)]
    more = f", and {t_s.size - LISTED} more" if t_s.size > LISTED else ""
    return "m0r_kgm = " + ", ".join(parts) + more
