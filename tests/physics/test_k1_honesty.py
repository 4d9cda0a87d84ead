"""k1 that knows when it is wrong: 200 passes from the independent simulator
with the departures of a real site, analyzed as a user would.

Departures, drawn per log (one machine, its sensors) and per pass:

| departure | range |
|---|---|
| sensor gains | +-4 % (uniform), drum and frame apart |
| masses and m0r | normal within their default tolerances (clipped at 2 sigma) |
| k2, k3 | +-20 % (uniform) |
| c2, c3 | x0.5 to x2 (log-uniform) |
| stiffness along the pass | +-20 % end to end in 15 % of the passes, +-2 % otherwise |
| ramps | 3-8 s |
| contact | unilateral always: the drum leaves the soil where the physics says |
| noise, pickup lag | 0.05-0.5 m/s^2, 20-60 ms |

The machine file is the nominal one with default tolerances. Printed (``pytest
-s``): coverage of the 95 % intervals over the passes that give a ``k1``, their
median width, the share of ``ok`` passes (over all, and over the passes where
the linear model holds: drum on the soil, soil even along the pass), ``ok``
passes farther from the truth than twice their half-width, the coverage of
``k1`` through the contact loss, and the goodness-of-fit distribution on the
sound passes behind ``pipeline.fit.adequacy.GOF_MIN``. A pass whose stiffness
varies counts as covered when its interval covers either crossing's stiffness
or the steady mean.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model import omega_n3

from .honesty_batch import (
    LogPlan,
    PassPlan,
    analyze_logs,
    cache_folder,
    covered,
    machine_file,
    track_coverage,
    write_logs,
)

N_LOGS = 50
PASSES_PER_LOG = 4


def robustness_plans(n_logs: int = N_LOGS, seed: int = 2026) -> list[LogPlan]:
    rng = np.random.default_rng(seed)
    plans = []
    for i in range(n_logs):
        kind = ("paper_low", "paper_low", "paper_low", "heavy", "paper")[i % 5]
        m = machine_file(kind)
        fac = {}
        for short, key in (("m1", "m1_kg"), ("m2", "m2_kg"), ("m3", "m3_kgm2"),
                           ("m23", "m23_kgm"), ("m0r", "m0r_kgm")):
            s = m.tolerance(key)
            fac[short] = float(np.clip(rng.normal(1.0, s), 1 - 2 * s, 1 + 2 * s))
        fac.update(k2=float(rng.uniform(0.8, 1.2)), k3=float(rng.uniform(0.8, 1.2)),
                   c2=float(np.exp(rng.uniform(np.log(0.5), np.log(2.0)))),
                   c3=float(np.exp(rng.uniform(np.log(0.5), np.log(2.0)))))
        k_base = float(np.exp(rng.uniform(np.log(1e7), np.log(4.5e7))))
        w_op = float(rng.uniform(1.6, 2.2)) * omega_n3(m, k_base)
        k = k_base
        passes = []
        for _ in range(PASSES_PER_LOG):
            grad = float(rng.uniform(-0.2, 0.2)) if rng.uniform() < 0.15 else \
                float(rng.uniform(-0.02, 0.02))
            passes.append(PassPlan(k, float(rng.uniform(0.08, 0.3)), w_op,
                                   float(rng.uniform(3.0, 8.0)), float(rng.uniform(3.0, 8.0)),
                                   t_steady=5.0, gradient=grad))
            k *= 1.0 + float(rng.uniform(0.0, 0.12))
        plans.append(LogPlan(f"robust{i:02d}", kind, fac, float(rng.uniform(0.96, 1.04)),
                             float(rng.uniform(0.96, 1.04)), tuple(passes),
                             drum_noise=float(rng.uniform(0.05, 0.5)),
                             lag_s=float(rng.uniform(0.02, 0.06)), markers=bool(i % 2),
                             seed=100 + i))
    return plans


@pytest.fixture(scope="module")
def outcomes(request):
    folder = cache_folder(request, "honesty-robustness")
    logs = write_logs(folder, robustness_plans())
    rows = analyze_logs([p for p, _ in logs])
    out = []
    for (_, truth), file_rows in zip(logs, rows, strict=True):
        assert len(file_rows) == len(truth), (len(file_rows), len(truth))
        for row, tr in zip(file_rows, truth, strict=True):
            cov, err = covered(row, tr)
            half = 0.5 * math.log(row["k1_high_n_per_m"] / row["k1_low_n_per_m"]) \
                if np.isfinite(row["k1_n_per_m"]) else math.nan
            in_air = tr["lifted_sweep"] > 0.0 or tr["lifted_steady"] > 0.0
            out.append(dict(status=row["status"], covered=cov, err=err, half=half,
                            in_air=in_air, varying=abs(tr["plan"]["gradient"]) > 0.05,
                            message=row["message"], gof=row["fit_gof_ratio"],
                            rel_std=row["k1_rel_std"], noise=row["noise_rms_mps2"],
                            contact=_contact_covered(row, tr),
                            contact_err=_contact_err(row, tr), scale=row["drum_scale"],
                            mode=row["operating_mode"],
                            air=(tr["lifted_sweep"], tr["lifted_steady"]),
                            gof_limit=row["fit_gof_limit"], z=row["k1_ends_z"],
                            track=track_coverage(row, tr), law=row.get("damping_law", "")))
    _print(out)
    return out


def _contact_covered(row: dict, truth: dict) -> bool | None:
    """Whether ``k1_contact_*`` covers the truth (None without one)."""
    k, lo, hi = (row.get(c, math.nan) for c in ("k1_contact_n_per_m", "k1_contact_low_n_per_m",
                                                "k1_contact_high_n_per_m"))
    if not np.isfinite(k):
        return None
    return any(lo <= v <= hi for v in (truth["k1_up"], truth["k1_down"], truth["k1_steady"])
               if np.isfinite(v))


def _contact_err(row: dict, truth: dict) -> tuple[float, float]:
    k, lo, hi = (row.get(c, math.nan) for c in ("k1_contact_n_per_m", "k1_contact_low_n_per_m",
                                                "k1_contact_high_n_per_m"))
    if not np.isfinite(k):
        return (math.nan, math.nan)
    return math.log(k / truth["k1_steady"]), 0.5 * math.log(hi / lo)


def _numbered(o: dict) -> bool:
    """The pass gives a number with an interval: a k1, or one through the contact loss."""
    return np.isfinite(o["err"]) or o["contact"] is not None


def _print(out: list[dict]) -> None:
    with_k1 = [o for o in out if np.isfinite(o["err"])]
    ok = [o for o in out if o["status"] == "ok"]
    contact = [o for o in out if not o["in_air"]]
    statuses = {s: sum(o["status"] == s for o in out) for s in sorted({o["status"] for o in out})}
    print(f"\nrobustness batch: {len(out)} passes, statuses {statuses}")
    print(f"  coverage of the 95 % intervals, passes with a k1 ({len(with_k1)}): "
          f"{100 * np.mean([o['covered'] for o in with_k1]):.1f} %")
    print(f"  coverage, ok passes ({len(ok)}): {100 * np.mean([o['covered'] for o in ok]):.1f} %")
    print(f"  median 95 % half-width, ok: {100 * np.median([o['half'] for o in ok]):.2f} %")
    print(f"  median |error|, ok: {100 * np.median(np.abs([o['err'] for o in ok])):.2f} %")
    print(f"  ok share: {100 * len(ok) / len(out):.1f} % of all; "
          f"{100 * np.mean([o['status'] == 'ok' for o in contact]):.1f} % of the "
          f"{len(contact)} passes whose drum never left the soil")
    for label, sel in (("drum in the air at times", [o for o in out if o["in_air"]]),
                       ("stiffness varying > 5 %", [o for o in out if o["varying"]])):
        st = {s: sum(o["status"] == s for o in sel) for s in sorted({o["status"] for o in sel})}
        print(f"  {label} ({len(sel)}): {st}")
    sound = [o for o in out if not o["in_air"] and not o["varying"]]
    g = np.array([o["gof"] for o in sound if np.isfinite(o["gof"])])
    if g.size:
        print(f"  goodness of fit, {g.size} passes in contact on homogeneous soil: ratio "
              f"median {np.median(g):.2f}, 95th {np.percentile(g, 95):.2f}, "
              f"max {g.max():.2f} (limit {np.nanmin([o['gof_limit'] for o in sound]):.2f}+)")
        z = np.array([o["z"] for o in sound if np.isfinite(o["z"])])
        print(f"  ends' disagreement there: median {np.median(z):.2f}, 95th "
              f"{np.percentile(z, 95):.2f}, max {z.max():.2f} standard deviations")
    for o in sound:
        if o["status"] != "ok":
            print(f"    {o['status']}: err {100 * o['err']:+.2f} % ({o['err'] / o['rel_std']:+.1f} "
                  f"sigma), envelope noise {o['noise']:.3f} m/s^2: {o['message'][:80]}")
    far = [o for o in ok if abs(o["err"]) > 2.0 * o["half"]]
    print(f"  ok passes beyond twice their half-width: {len(far)}")
    laws = {law: sum(o["law"] == law for o in ok) for law in ("viscous", "either", "loss_factor")}
    print(f"  damping law of the ok passes (viscous soils): {laws}")
    cc = [o["contact"] for o in out if o["contact"] is not None]
    print(f"  k1 through the contact loss (unilateral model): {len(cc)} passes, "
          f"{100 * np.mean(cc) if cc else math.nan:.1f} % covered")
    for o in out:
        if o["contact"] is False:
            print(f"    contact k1 not covered: err {100 * o['contact_err'][0]:+.2f} %, half "
                  f"{100 * o['contact_err'][1]:.2f} %, air sweep/steady "
                  f"{100 * o['air'][0]:.1f}/{100 * o['air'][1]:.1f} %, {o['mode']}")
    print(f"  passes giving a number with an interval: "
          f"{100 * np.mean([_numbered(o) for o in out]):.1f} %")
    for o in ok:
        if not o["covered"]:
            print(f"    not covered: err {100 * o['err']:+.2f} %, half {100 * o['half']:.2f} %, "
                  f"in air {o['in_air']}, varying {o['varying']}")


@pytest.mark.slow
def test_intervals_cover_the_truth_on_a_real_site(outcomes):
    with_k1 = [o for o in outcomes if np.isfinite(o["err"])]
    assert len(outcomes) >= 200
    assert np.mean([o["covered"] for o in with_k1]) >= 0.90


@pytest.mark.slow
def test_most_passes_get_a_number(outcomes):
    # ok where the linear model holds (the drum on the soil, the soil even
    # along the pass); elsewhere a number with an interval: a k1, or one
    # through the contact loss from the unilateral model
    holds = [o for o in outcomes if not o["in_air"] and not o["varying"]]
    assert np.mean([o["status"] == "ok" for o in holds]) >= 0.80
    assert np.mean([_numbered(o) for o in outcomes]) >= 0.80
    contact = [o["contact"] for o in outcomes if o["contact"] is not None]
    assert np.mean(contact) >= 0.90


@pytest.mark.slow
def test_no_viscous_soil_is_read_as_a_loss_factor(outcomes):
    """The batch's soils are viscous, and it was not used to set the law's
    threshold (:data:`pipeline.fit.damping_law.LAW_DECIDED_CHI2`): none of its
    ``ok`` passes may be read under a loss factor."""
    ok = [o for o in outcomes if o["status"] == "ok"]
    assert [o for o in ok if o["law"] == "loss_factor"] == []


@pytest.mark.slow
def test_no_ok_pass_is_far_off(outcomes):
    ok = [o for o in outcomes if o["status"] == "ok"]
    assert [o for o in ok if abs(o["err"]) > 2.0 * o["half"]] == []


@pytest.mark.slow
def test_tracks_cover_the_soil_on_a_real_site(outcomes):
    """The stiffness track's points against the soil at each point, over the
    whole batch: machine and sensors off their file, soil varying, lift-off."""
    groups = {"in contact, even soil": lambda o: not o["in_air"] and not o["varying"],
              "soil varying": lambda o: o["varying"], "drum in the air": lambda o: o["in_air"]}
    print("\nstiffness tracks: points covered / with a value, median RMS error per pass")
    for name, pick in groups.items():
        sel = [o["track"] for o in outcomes if pick(o) and o["track"][0] > 0]
        n, c = sum(t[0] for t in sel), sum(t[1] for t in sel)
        print(f"  {name}: {len(sel)} passes with a track, {c}/{n} points covered "
              f"({100 * c / max(n, 1):.1f} %), median RMS {100 * np.median([t[2] for t in sel]):.2f} %")
    tracked = [o["track"] for o in outcomes if o["track"][0] > 0]
    n, c = sum(t[0] for t in tracked), sum(t[1] for t in tracked)
    print(f"  all: {len(tracked)} of {len(outcomes)} passes, {100 * c / n:.1f} % of points covered")
    assert len(tracked) >= 0.8 * len(outcomes)
    assert c / n >= 0.90
