"""Small numerical steps of the ``k1`` fit's search: the grid minimum, the
parabola through it, and the start of the reweighted solve."""

from __future__ import annotations

import numpy as np


def grid_argmin(costs: np.ndarray) -> tuple[int, int]:
    """Index of the smallest evaluated cost (NaN: not evaluated)."""
    filled = np.where(np.isnan(costs), np.inf, costs)
    i, j = np.unravel_index(int(np.argmin(filled)), costs.shape)
    return int(i), int(j)


def parabola_vertex(x: np.ndarray, cost: np.ndarray, i: int) -> float:
    """Abscissa of the minimum of the parabola through ``(x, cost)`` at ``i - 1``,
    ``i``, ``i + 1``, kept between those neighbours; ``x[i]`` at an edge, for a
    non-convex triple or a non-finite cost."""
    if i <= 0 or i >= x.size - 1:
        return float(x[i])
    (x0, x1, x2), (c0, c1, c2) = x[i - 1:i + 2], cost[i - 1:i + 2]
    if not np.all(np.isfinite([c0, c1, c2])):
        return float(x[i])
    d01, d12 = (c1 - c0) / (x1 - x0), (c2 - c1) / (x2 - x1)
    curvature = (d12 - d01) / (x2 - x0)
    if curvature <= 0:
        return float(x1)
    # the slope halfway between x0 and x1 is d01; it falls to zero at the vertex
    v = 0.5 * (x0 + x1) - d01 / (2.0 * curvature)
    return float(np.clip(v, x0, x2))


def reweighted_start(sol, n: int, weight: float, lo, hi) -> np.ndarray:
    """One Gauss-Newton step from a solve with unit data weight to the optimum
    with the data rows divided by ``weight`` (the prior rows after them kept),
    held inside the bounds; the solve's own point if the step is not finite."""
    J = np.array(sol.jac, dtype=float)
    r = np.array(sol.fun, dtype=float)
    J[:n] /= weight
    r[:n] /= weight
    step = np.linalg.lstsq(J, -r, rcond=None)[0]
    if not np.all(np.isfinite(step)):
        return sol.x
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    margin = 1e-9 * np.maximum(1.0, np.abs(hi - lo))
    return np.clip(sol.x + step, lo + margin, hi - margin)
