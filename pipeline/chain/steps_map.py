"""The chain's map step, for a log with GNSS position.

Loaded by the chain's file steps (:mod:`.steps_file`) only when a log has
position, so the map stage (pyproj, shapely) loads only then.
"""

from __future__ import annotations

from ..errors import PipelineError
from ..io.spot_tests import read_spot_tests
from ..maps import build_lot_map
from ..numeric import numeric_warnings


def lot_map(rec, passes, map_options: dict | None, noted) -> object | None:
    """The map of a log with position, or None when it cannot be made (the
    reason is then a warning through ``noted``)."""
    opts = dict(map_options or {})
    if opts.get("spot_tests"):
        opts["spot_tests"] = _spot_tests(str(opts["spot_tests"]), noted)
    try:
        with numeric_warnings(noted(None), f"{rec.source}: map of the lot"):
            result, notes = build_lot_map(rec.gnss, rec.machine, [p.window for p in passes],
                                          [p.result for p in passes], **opts)
    except Exception as err:  # noqa: BLE001 - the map is not worth the file
        noted(None)(f"{rec.source}: map of the lot failed: {type(err).__name__}: {err}")
        return None
    channel = "/gnss/fix" if rec.format == "mcap" else "latitude_deg"
    for text, t_s in notes:
        where = "" if t_s is None else f" at t={t_s:.3f} s ({rec.iso(t_s)})"
        noted(t_s)(f"{rec.source}: {channel}{where}: {text}")
    return result


def _spot_tests(path: str, noted):
    """``--spot-tests FILE`` read (None, with a warning, when it cannot be)."""
    try:
        spots, notes = read_spot_tests(path)
    except PipelineError as err:
        noted(None)(f"{err}: no spot tests in the map")
        return None
    for text in notes:
        noted(None)(text)
    return spots
