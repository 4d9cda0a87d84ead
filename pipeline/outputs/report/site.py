"""The report's first screen for a site: its lots' verdicts and the site's map.

When the run's map is the site's (several logs with position in one store, or
a lot file given with ``--lot``), the report opens on what the site engineer
asks: is each lot accepted (every target met over its whole area) or where to
roll again, and the map over every input, day and machine, rebuilt from the
site's store (:mod:`pipeline.site.merge`), not one file's.
"""

from __future__ import annotations

import contextlib
import html
import os
from collections.abc import Mapping, Sequence

# the outputs' Rerun package (not the SDK): its site recording, and with it
# the SDK, loads only for a site with a map (``rerun.site`` at the call)
from .. import rerun
from ..map.cells import MapCells, from_site
from ..units import fmt, plural
from .map import key_caption, map_figure


def _targets(t: Mapping) -> str:
    parts = []
    if t.get("passes") is not None:
        parts.append(f"{int(t['passes'])} passes")
    if t.get("k1_n_per_m") is not None:
        parts.append(f"k1 ≥ {fmt(t['k1_n_per_m'] / 1e6)} MN/m")
    if t.get("modulus_mn_per_m2") is not None:
        parts.append(f"modulus ≥ {fmt(t['modulus_mn_per_m2'])} MN/m²")
    return ", ".join(parts) or "no target: rolled over its whole area"


def _lacks(what: Mapping) -> str:
    out = []
    for name, v in what.items():
        if name in ("passes", "unrolled"):
            out.append(f"{v['cells']} cells short of the passes (fewest {v['pass_count_min']}"
                       + (f", {v['unrolled_cells']} not rolled" if v["unrolled_cells"] else "")
                       + ")")
        else:
            unit = "MN/m²" if name == "modulus" else "MN/m"
            med = v.get("median")
            text = f"{v['cells']} cells below the {name} target"
            if med is not None:
                text += f" (median {fmt(med if name == 'modulus' else med / 1e6)} {unit})"
            out.append(text)
    return "; ".join(out)


def lot_verdict(lot: Mapping) -> tuple[bool, str]:
    """``(accepted, sentence)`` of one lot (``summary.json`` ``site.lots[]``)."""
    name = str(lot.get("name", "lot"))
    every = lot.get("area_at_every_target_pct")
    targets = _targets(lot.get("targets") or {})
    areas = list(lot.get("roll_again") or [])
    if not areas and every is not None and every >= 100.0 - 1e-9:
        return True, f"{name}: accepted: every target met over its whole area ({targets})."
    n = int(lot.get("roll_again_areas") or len(areas))
    share = "" if every is None else f" {fmt(every)} % of its area meets every target;"
    return False, (f"{name}: roll again:{share} {n} area{'s' if n != 1 else ''} to roll "
                   f"again ({targets}).")


def _area_items(lot: Mapping) -> list[str]:
    items = []
    for a in lot.get("roll_again") or []:
        items.append(f"{fmt(a['area_m2'])} m² around {a['centre_latitude_deg']:.6f}° N, "
                     f"{a['centre_longitude_deg']:.6f}° E: {_lacks(a.get('lacks') or {})}")
    return items


def site_block(doc: Mapping, cells: MapCells | None) -> str:
    """The HTML of the site's first screen (``doc``: ``summary.json`` ``site``)."""
    st = doc.get("map") or {}
    machines = list(st.get("machines") or [])
    head = (f"The site: {plural(int(doc.get('inputs', 0)), 'log')}, "
            f"{plural(len(machines), 'machine')}, {st.get('cells', 0)} cells rolled "
            f"({fmt(st.get('area_m2') or 0.0)} m²)")
    out = [f'<section id="site"><h2>{html.escape(head)}</h2>']
    lots = list(doc.get("lots") or [])
    if lots:
        out.append('<ul class="verdict">')
        for lot in lots:
            ok, text = lot_verdict(lot)
            cls = "ok" if ok else "fail"
            out.append(f'<li class="{cls}"><b>{html.escape(text)}</b>')
            items = _area_items(lot)
            if items:
                out.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items)
                           + "</ul>")
            out.append("</li>")
        out.append("</ul>")
    else:
        out.append("<p>No lot file (<code>--lot</code>): no verdict of targets; the map "
                   "covers every log of the site.</p>")
    if cells is not None and cells.col.size:
        title = "The site's map, over every log" + (" (red outline: roll again)"
                                                   if cells.roll_again.size else "")
        out.append(f'<img alt="the site\'s map" src="{map_figure(cells, title)}">')
        out.append(key_caption(cells))
    out.append("<p class=\"caption\">Rebuilt from the site's store over every input, day and "
               "machine; each file's own map is in its section below. The site's recording: "
               "<code>site.rrd</code>.</p></section>")
    return "\n".join(out)


def shows_site(records: Sequence[Mapping], doc: Mapping) -> bool:
    """Whether the report opens on the site: several logs with position in its
    store, or a lot file given."""
    mapped = sum(1 for r in records if r.get("map"))
    return bool(doc.get("lots")) or mapped > 1


def site_outputs(out_dir: str | os.PathLike, records: Sequence[Mapping], outcome) -> str:
    """The site's first screen (HTML, empty when the report opens on the files)
    and ``site.rrd``, written (or an earlier run's removed) to match.

    ``outcome``: :class:`pipeline.site.build.SiteOutcome`.
    """
    path = os.path.join(os.fspath(out_dir), "site.rrd")
    site, doc = outcome.site, outcome.doc
    if site is None or not shows_site(records, doc):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
        return ""
    ids = [int(i) for _, cells, _ in outcome.roll_again for i in cells]
    cells = from_site(site.cells, site.epsg, site.cell_m, int(doc.get("inputs") or 0), ids)
    verdicts = [lot_verdict(lot)[1] for lot in doc.get("lots") or []]
    rerun.site.write_site_rrd(path, cells, verdicts)
    return site_block(doc, cells)
