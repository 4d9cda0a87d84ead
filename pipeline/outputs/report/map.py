"""The report's map of a lot: last ``k1`` and pass count per cell, and the
lot's statistics and compaction curve, for a log with position."""

from __future__ import annotations

import html

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Patch, Rectangle

# the map's spot tests (scipy.stats, pyproj) load only for a log with spot
# tests (``maps.spots`` at the call)
from ... import maps
from ..lanes import pass_lanes
from ..map.cells import NO_K1_HATCH, MapCells, from_lot_map, legend_entries, raster
from ..units import fmt
from .canvas import new_figure, png
from .map_curve import curve_html, lane_curves

#: Width of the map figure (inches); its height follows the lot's shape.
MAP_WIDTH_IN = 10.0
#: Face and hatch colours of a rolled cell without k1 (:data:`.map.cells.NO_K1_RGB`).
NO_K1_FACE, NO_K1_EDGE = "#c8c8c8", "#7a7a7a"


def _no_k1_patches(ax, cells: MapCells, extent: list[float]) -> None:
    """The rolled cells without a k1: light grey squares, hatched, over the k1 panel."""
    none = ~cells.has_k1
    m = cells.cell_m
    x0, y0 = extent[0] - cells.col.min() * m, extent[2] - cells.row.min() * m
    squares = [Rectangle((x0 + c * m, y0 + r * m), m, m)
               for c, r in zip(cells.col[none], cells.row[none], strict=True)]
    if squares:
        ax.add_collection(PatchCollection(squares, facecolor=NO_K1_FACE, hatch=NO_K1_HATCH,
                                          edgecolor=NO_K1_EDGE, linewidth=0.0))


def _roll_again(ax1, ax2, cells: MapCells, extent: list[float]) -> None:
    """Red outlines of the cells in a lot's roll-again areas, on both panels."""
    if not cells.roll_again.size:
        return
    m = cells.cell_m
    x0, y0 = extent[0] - cells.col.min() * m, extent[2] - cells.row.min() * m
    i = cells.roll_again
    for ax in (ax1, ax2):
        ax.add_collection(PatchCollection(
            [Rectangle((x0 + c * m, y0 + r * m), m, m)
             for c, r in zip(cells.col[i], cells.row[i], strict=True)],
            facecolor="none", edgecolor="#d62728", linewidth=0.6))


def _legend(fig, cells: MapCells) -> None:
    """The key under both panels: the kinds of ground, and what the values stand on."""
    entries = legend_entries(cells)
    handles = [Patch(facecolor="#3b528b", label=entries[0]),
               Patch(facecolor=NO_K1_FACE, hatch=NO_K1_HATCH, edgecolor=NO_K1_EDGE,
                     label=entries[1]),
               Patch(facecolor="white", edgecolor="0.3", label=entries[2])]
    if cells.roll_again.size:
        handles.append(Patch(facecolor="none", edgecolor="#d62728",
                             label=f"red outline: roll again ({cells.roll_again.size} cells)"))
    note = "; ".join(entries[3:])
    fig.legend(handles=handles, loc="outside lower center", ncols=1, fontsize="small",
               frameon=False, title=note, title_fontsize="small")


def map_figure(cells: MapCells, title: str = "") -> str:
    """:func:`map_plot` as a PNG data URL."""
    return png(map_plot(cells, title))


def map_plot(cells: MapCells, title: str = ""):
    """Two panels side by side, north up: last k1 (MN/m) and passes per cell,
    with the key (:func:`.map.cells.legend_entries`) under them (a matplotlib
    Figure, not yet drawn)."""
    k1, extent = raster(cells, cells.k1_last_n_per_m / 1e6)
    passes, _ = raster(cells, cells.pass_count.astype(float))
    w, h = extent[1] - extent[0], extent[3] - extent[2]
    fig = new_figure((MAP_WIDTH_IN, max(3.0, min(9.0, 0.4 * MAP_WIDTH_IN * h / max(w, 1e-9)
                                                  + 1.0)) + 0.7))
    fig.set_layout_engine("constrained")
    if title:
        fig.suptitle(title)
    ax1, ax2 = fig.subplots(1, 2)
    im = ax1.imshow(k1, origin="lower", extent=extent, cmap="viridis", interpolation="nearest")
    _no_k1_patches(ax1, cells, extent)
    fig.colorbar(im, ax=ax1, label="last k1 (MN/m)", shrink=0.8)
    n_max = max(int(cells.pass_count.max(initial=0)), 1)
    cmap = ListedColormap([f"C{i % 10}" for i in range(n_max)])
    norm = BoundaryNorm(np.arange(0.5, n_max + 1.5), n_max)
    im2 = ax2.imshow(passes, origin="lower", extent=extent, cmap=cmap, norm=norm,
                     interpolation="nearest")
    fig.colorbar(im2, ax=ax2, label="passes (vibrating)", ticks=np.arange(1, n_max + 1),
                 shrink=0.8)
    for ax, name in ((ax1, "last k1 per cell"), (ax2, "passes per cell")):
        ax.set_title(name)
        ax.set_xlabel(f"easting (m, from {cells.e0_m:.0f} m, EPSG:{cells.epsg})")
        ax.set_aspect("equal")
        ax.set_ylabel(f"northing (m, from {cells.n0_m:.0f} m)")
    _roll_again(ax1, ax2, cells, extent)
    _legend(fig, cells)
    return fig


def _stats_rows(stats: dict) -> list[tuple[str, str]]:
    def mn(v):
        return "" if v is None else fmt(v / 1e6) + " MN/m"

    rows = [("mapped area", f"{stats['area_m2']:.1f} m² ({stats['cells']} cells of "
                            f"{stats['cell_m']:g} m)"),
            ("cells with a k1", f"{fmt(stats['cells_with_k1_pct'] or 0.0)} %"),
            ("k1 mean, SD", f"{mn(stats['k1_mean_n_per_m'])}, {mn(stats['k1_sd_n_per_m'])}"),
            ("k1 coefficient of variation",
             "" if stats["k1_cv_pct"] is None else f"{fmt(stats['k1_cv_pct'])} %")]
    if "area_at_target_k1_pct" in stats:
        rows.append((f"area with k1 ≥ {mn(stats['target_k1_n_per_m'])}",
                     f"{fmt(stats['area_at_target_k1_pct'] or 0.0)} %"))
    if "area_at_target_passes_pct" in stats:
        rows.append((f"area with ≥ {stats['target_passes']} passes",
                     f"{fmt(stats['area_at_target_passes_pct'] or 0.0)} %"))
    by = stats.get("area_pct_by_min_passes", {})
    rows.append(("area by passes", ", ".join(f"≥{k}: {fmt(v)} %" for k, v in by.items())))
    return rows


def spot_figure(reg: dict) -> str | None:
    """Modulus against the cell's k1 per spot test, the regression over all of
    them and its 95 % prediction interval."""
    fit = reg.get("all")
    pts = [p for p in reg.get("points", []) if p["k1_n_per_m"] is not None]
    if fit is None or not pts:
        return None
    fig = new_figure((6.5, 4.0))
    fig.set_layout_engine("constrained")
    ax = fig.subplots()
    for i, kind in enumerate(sorted({p["test_type"] for p in pts})):
        sel = [p for p in pts if p["test_type"] == kind]
        ax.plot([p["k1_n_per_m"] / 1e6 for p in sel], [p["modulus_pa"] / 1e6 for p in sel],
                "o", color=f"C{i}", label=kind)
    k = np.linspace(min(p["k1_n_per_m"] for p in pts), max(p["k1_n_per_m"] for p in pts), 50)
    mid, lo, hi = maps.spots.prediction_interval(fit, k)
    ax.plot(k / 1e6, mid / 1e6, "k-", lw=1, label=f"fit, R² {fit['r2']:.2f}")
    ax.fill_between(k / 1e6, lo / 1e6, hi / 1e6, color="0.8", alpha=0.6,
                    label="95 % prediction interval")
    ax.set_xlabel("k1 of the test's cell, last pass (MN/m)")
    ax.set_ylabel("spot test modulus (MPa)")
    ax.legend(fontsize="small")
    return png(fig)


def _spot_lines(reg: dict) -> list[str]:
    out = ["<h3>Spot tests against k1</h3>",
           f"<p>{reg['matched']} of {reg['tests']} spot tests lie on mapped cells with a k1.</p>"]
    src = spot_figure(reg)
    if src:
        out.append(f'<img alt="spot tests against k1" src="{src}">')
    for name, fit in [("all", reg.get("all")), *sorted(reg.get("by_type", {}).items())]:
        if fit is None:
            continue
        r2 = "" if fit["r2"] is None else f", R² {fit['r2']:.2f}"
        out.append(f"<p>{html.escape(name)}: modulus = {fit['intercept_pa'] / 1e6:.1f} MPa + "
                   f"{fit['slope_pa_per_n_per_m']:.3g} Pa per N/m × k1{r2} (n = {fit['n']}, "
                   f"residual SD {fit['residual_sd_pa'] / 1e6:.1f} MPa)</p>")
    return out


def key_caption(cells: MapCells) -> str:
    """The figure's key as text a reader can search."""
    return ('<p class="caption">' + html.escape(". ".join(
        e[0].upper() + e[1:] for e in legend_entries(cells))) + ".</p>")


def map_section(fr) -> list[str]:
    """HTML of the map: figure, statistics, the lot's compaction curve."""
    m = fr.lot_map
    if m is None:
        return []
    cells = from_lot_map(m)
    out = ["<h3>Map of the lot</h3>", f'<img alt="map of the lot" src="{map_figure(cells)}">',
           key_caption(cells), "<table><tbody>"]
    out += [f"<tr><th>{html.escape(a)}</th><td>{html.escape(b)}</td></tr>"
            for a, b in _stats_rows(m.stats)]
    out.append("</tbody></table>")
    lanes = pass_lanes(fr)
    text = ("per lane, each of its passes counted over the lane: the mean k1 of the cells "
            "that pass measured" if lanes is not None else
            "by each cell's own pass number: the mean k1 of the cells at their n-th pass")
    out.append(f"<p>The lot's compaction curve, {text} (a lane change is never read as "
               "the soil softening):</p>")
    out += curve_html(lane_curves(m, lanes, [p.result.pass_no for p in fr.passes]))
    if m.stats.get("cells_with_k1_pct") is not None and any(
            str(s) == "pass" for s in m.passes.k1_source):
        out.append('<p class="warn">Cells carry their pass\'s single k1 where the pass has '
                   "no stiffness track: the map then shows pass means, not the soil under "
                   "each cell.</p>")
    if m.stats.get("spot_tests"):
        out += _spot_lines(m.stats["spot_tests"])
    return out
