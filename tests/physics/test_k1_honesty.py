"""k1 that knows when it is wrong: 200 passes from the independent simulator
with the departures of a real site, analyzed as a user would.

Departures, drawn per log (one machine, its sensors) and per pass:

| departure | range |
|---|---|
| sensor gains | +-4 % (uniform), drum and frame apart |
| masses and m0r | normal within their default tolerances (clipped at 2 sigma) |
| k2, k3 | +-20 % (uniform) |
| c2, c3 | x0.5 to x2 (log-uniform) |
| stiffness along the pass | +-20 % end to end in 3 passes of 10, +-2 % otherwise |
| ramps | 3-8 s |
| contact | unilateral always: the drum leaves the soil where the physics says |
| noise, pickup lag | 0.05-0.5 m/s^2, 20-60 ms |

The machine file is the nominal one with default tolerances. Printed (``pytest
-s``): coverage of the 95 % intervals over the passes that give a ``k1``, their
median width, the share of ``ok`` passes (over all, and over passes in which
the drum stayed on the soil), and ``ok`` passes farther from the truth than
twice their half-width. A pass whose stiffness varies counts as covered when
its interval covers either crossing's stiffness or the steady mean.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.model import omega_n3

from .honesty_batch import LogPlan, PassPlan, analyze_logs, covered, machine_file, write_logs

N_LOGS = 50
PASSES_PER_LOG = 4


def robustness_plans(n_logs: int = N_LOGS, seed: int = 2026) -> list[LogPlan]:
    rng = np.random.default_rng(seed)
    plans = []
    for i in range(n_logs):
        kind = ("paper_low", "paper_low", "paper", "heavy")[i % 4]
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
            grad = float(rng.uniform(-0.2, 0.2)) if rng.uniform() < 0.3 else \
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
    folder = request.config.cache.mkdir("honesty-robustness")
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
                            message=row["message"]))
    _print(out)
    return out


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
    far = [o for o in ok if abs(o["err"]) > 2.0 * o["half"]]
    print(f"  ok passes beyond twice their half-width: {len(far)}")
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
    ok = [o for o in outcomes if o["status"] == "ok"]
    assert len(ok) / len(outcomes) >= 0.80


@pytest.mark.slow
def test_no_ok_pass_is_far_off(outcomes):
    ok = [o for o in outcomes if o["status"] == "ok"]
    assert [o for o in ok if abs(o["err"]) > 2.0 * o["half"]] == []
