"""``site.rrd``: the site's map as a recording, beside each log's own.

Each log's recording is written as that log finishes, before the site's map
exists; the site's map (every input, day and machine, rebuilt from the store)
and its lots' verdicts go into one more recording at the end of the run. It
opens on its map: the geographic view, the top view with its key
(:func:`.rerun.map.log_cells`) and a document with the verdicts.
"""

from __future__ import annotations

import os

import rerun as rr
import rerun.blueprint as rrb

from ...io.atomic import atomic_path
from ..map.cells import MapCells
from .map import log_cells

SITE_RRD = "site.rrd"


def site_blueprint() -> rrb.Blueprint:
    """The site's map: geographic view beside the top view and the verdicts."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.MapView(origin="/map/geo", name="The site's map: cells coloured by last k1",
                        zoom=20.0),
            rrb.Vertical(
                rrb.Spatial2DView(origin="/map/top", name="Top view (m, north up): last k1 "
                                  "per cell, with its key"),
                rrb.TextDocumentView(origin="/map/caption", name="The lots and the key"),
                row_shares=[3, 2]),
            column_shares=[1, 1]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"))


def write_site_rrd(path: str | os.PathLike, cells: MapCells, verdicts: list[str]) -> None:
    """Write the site's recording to ``path`` atomically (``verdicts``: one
    sentence per lot, :func:`.report.site.lot_verdict`)."""
    about = (f"**The site's map**, over {cells.inputs} logs of every day and machine.\n\n"
             + ("\n".join(f"- {v}" for v in verdicts) if verdicts else
                "No lot file (`--lot`): no verdict of targets."))
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream("roller_pipeline", recording_id="site")
        rec.save(os.fspath(tmp), default_blueprint=site_blueprint())
        try:
            log_cells(rec, cells, about)
        finally:
            rec.disconnect()
