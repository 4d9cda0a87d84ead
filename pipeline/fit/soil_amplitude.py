"""The soil's amplitude dependence: ``k1`` at one amplitude setting over
``k1`` at another, from the passes of one file.

A soil that stiffens (or softens) with the load reads a different ``k1`` at a
higher eccentric moment: the contact force amplitude
(``contact_force_amplitude_n``) grows with the setting. Where a file has
passes at two settings (contract v3 ``m0r_kgm``), each pair of consecutive
passes at different settings gives the log ratio of their ``k1`` (the higher
setting's over the lower's); the pairs' weighted mean and its 95 % interval
are the file's figure. Consecutive passes, because compaction between passes
and a change of lane enter the ratio too: without matching the passes by
position, the figure compares the file's passes in their order, and says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.priors import Z95
from .compaction import _log_sigma

#: Settings closer than this in log are one setting.
SAME_SETTING_LOG = 1e-6


@dataclass(frozen=True)
class AmplitudeDependence:
    """``k1`` at ``m0r_high_kgm`` over ``k1`` at ``m0r_low_kgm`` with its 95 %
    interval, from ``pairs`` pairs of consecutive passes; the mean contact
    force amplitudes at either setting (N)."""

    m0r_low_kgm: float
    m0r_high_kgm: float
    ratio: float
    ratio_low: float
    ratio_high: float
    pairs: int
    force_low_n: float
    force_high_n: float

    def text(self, source: str) -> str:
        """The file-level warning."""
        return (f"{source}: soil amplitude dependence: k1 at m0r {self.m0r_high_kgm:g} kg m "
                f"over k1 at {self.m0r_low_kgm:g} kg m = {self.ratio:.3f} "
                f"[{self.ratio_low:.3f}, {self.ratio_high:.3f}] (95 %; {self.pairs} pair(s) "
                f"of consecutive passes; contact force amplitude "
                f"{self.force_high_n / 1e3:.1f} kN against {self.force_low_n / 1e3:.1f} kN): "
                "the file's passes compared in their order, not matched by position, so "
                "compaction between them and a change of lane enter the ratio")


def _pass_k1(r) -> tuple[float, float, float] | None:
    """``(k1, 1-sigma of log k1, contact force)`` of a pass, or None: the
    linear ``k1`` of an ``ok`` pass (its per-pass uncertainty: what the file's
    passes share cancels in a ratio), the unilateral model's of a
    ``loss_of_contact`` one (its whole interval)."""
    row = r.row
    force = float(row.get("contact_force_amplitude_n", math.nan))
    if r.status == "ok" and np.isfinite(float(row.get("k1_n_per_m", math.nan))):
        k = float(row["k1_n_per_m"])
        s = float(row.get("k1_rel_std_pass", math.nan))
        if not (np.isfinite(s) and s > 0):
            s = _log_sigma(k, float(row["k1_low_n_per_m"]), float(row["k1_high_n_per_m"]))
        return k, s, force
    k = float(row.get("k1_contact_n_per_m", math.nan))
    if r.status == "loss_of_contact" and np.isfinite(k):
        return k, _log_sigma(k, float(row["k1_contact_low_n_per_m"]),
                             float(row["k1_contact_high_n_per_m"])), force
    return None


def amplitude_dependence(results) -> list[AmplitudeDependence]:
    """The file's figure for each pair of settings its consecutive passes
    ran at (usually one); empty where no two consecutive passes with a
    ``k1`` ran at different settings.

    Parameters
    ----------
    results : list of PassResult
        The passes of one file, any order.
    """
    got = []
    for r in sorted(results, key=lambda r: r.pass_no):
        k = _pass_k1(r)
        m0r = float(r.row.get("m0r_kgm", math.nan))
        if k is not None and np.isfinite(m0r) and np.isfinite(k[1]) and m0r > 0:
            got.append((m0r, *k))
    groups: dict[tuple[float, float], list] = {}
    for (ma, ka, sa, fa), (mb, kb, sb, fb) in zip(got, got[1:], strict=False):
        if abs(math.log(ma / mb)) < SAME_SETTING_LOG:
            continue
        (m_lo, k_lo, s_lo, f_lo), (m_hi, k_hi, s_hi, f_hi) = sorted(
            ((ma, ka, sa, fa), (mb, kb, sb, fb)))
        groups.setdefault((m_lo, m_hi), []).append(
            (math.log(k_hi / k_lo), s_lo**2 + s_hi**2, f_lo, f_hi))
    out = []
    for (m_lo, m_hi), pairs in groups.items():
        d, var, f_lo, f_hi = (np.array(v, float) for v in zip(*pairs, strict=True))
        w = 1.0 / var
        mean, sd = float(np.sum(w * d) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))
        out.append(AmplitudeDependence(m_lo, m_hi, math.exp(mean), math.exp(mean - Z95 * sd),
                                       math.exp(mean + Z95 * sd), len(pairs),
                                       float(np.nanmean(f_lo)) if np.isfinite(f_lo).any()
                                       else math.nan,
                                       float(np.nanmean(f_hi)) if np.isfinite(f_hi).any()
                                       else math.nan))
    return out
