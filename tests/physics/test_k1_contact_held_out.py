"""``k1`` through the contact loss on a batch of its own: drawn after the
contact fit's model term (``pipeline.fit.contactfit.CONTACT_MODEL_STD``) was
fixed on the robustness batch (``test_k1_honesty.py``), with new seeds, two
machines besides the paper's (a 4.5 t and a 1.2 t drum) and a contact law
other than the fit's: besides the linear unilateral soil, a soil whose
stiffness grows with the contact force, ``k(F) = k1 (F / W)^(1/3)``
(:func:`independent.line_contact_force`), and stiff soil where the drum jumps.

Goal: every ``k1_contact`` is covered by its 95 % interval, or left empty with
the reason in the pass's warnings. For the force-dependent soil ``k1`` is its
tangent stiffness at the static load; the interval may cover that or the
secant between the static load and the pass's peak contact force (the soil's
stiffness over the load the drum puts on it), as a varying soil's may cover
either crossing. Printed (``pytest -s``): coverage, the count left empty, by
operating mode and law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.chain import analyze_file
from pipeline.fit.soil_amplitude import amplitude_dependence
from pipeline.model import omega_n3

from .honesty_batch import LogPlan, PassPlan, analyze_logs, cache_folder, machine_file, write_logs

#: Drawn once the model term was fixed: seeds no earlier batch used.
SEED = 7301
KINDS = ("paper", "heavy", "light")
HERTZ = (("contact_exponent", 1.0 / 3.0),)


def held_out_plans(seed: int = SEED) -> list[LogPlan]:
    """Six logs of three passes: each machine with each contact law, soil
    from firm to very stiff, operating well above the resonance (lift-off,
    double jump on the stiffest)."""
    rng = np.random.default_rng(seed)
    plans = []
    for i in range(6):
        kind, law = KINDS[i % 3], ((), HERTZ)[i // 3]
        m = machine_file(kind)
        fac = {}
        for short, key in (("m1", "m1_kg"), ("m2", "m2_kg"), ("m0r", "m0r_kgm")):
            s = m.tolerance(key)
            fac[short] = float(np.clip(rng.normal(1.0, s), 1 - 2 * s, 1 + 2 * s))
        fac.update(k2=float(rng.uniform(0.85, 1.15)), k3=float(rng.uniform(0.85, 1.15)))
        passes = []
        for k in np.exp(np.sort(rng.uniform(np.log(2.5e7), np.log(8e7), 3))):
            w_op = min(float(rng.uniform(1.5, 2.2)) * omega_n3(m, float(k)), 330.0)
            passes.append(PassPlan(float(k), float(rng.uniform(0.1, 0.25)), w_op,
                                   float(rng.uniform(3.0, 5.0)), float(rng.uniform(3.0, 5.0)),
                                   t_steady=4.0, soil_extra=law))
        plans.append(LogPlan(f"contact{i:02d}", kind, fac, float(rng.uniform(0.97, 1.03)),
                             float(rng.uniform(0.97, 1.03)), tuple(passes),
                             drum_noise=float(rng.uniform(0.05, 0.4)),
                             lag_s=float(rng.uniform(0.02, 0.05)), seed=7400 + i))
    return plans


def soil_truths(truth: dict) -> list[float]:
    """The stiffnesses an interval may cover (N/m): at the crossings and the
    steady mean (tangent at the static load), and for a force-dependent soil
    its secant from the static load to the steady peak contact force."""
    out = [v for v in (truth["k1_up"], truth["k1_down"], truth["k1_steady"]) if np.isfinite(v)]
    p = dict(truth["plan"]["soil_extra"]).get("contact_exponent", 0.0)
    w, f_pk = truth["static_load_n"], truth["contact_force_peak_n"]
    if p and f_pk > w:
        delta0 = w / ((1.0 - p) * truth["k1_steady"])
        out.append((f_pk - w) / (delta0 * ((f_pk / w) ** (1.0 - p) - 1.0)))
    return out


def contact_outcome(row: dict, truth: dict) -> dict:
    """The contact ``k1`` of a pass against the truth."""
    k, lo, hi = (float(row.get(c, math.nan)) for c in (
        "k1_contact_n_per_m", "k1_contact_low_n_per_m", "k1_contact_high_n_per_m"))
    truths = soil_truths(truth)
    law = "hertz" if dict(truth["plan"]["soil_extra"]).get("contact_exponent") else "linear"
    out = dict(status=row["status"], mode=row["operating_mode"], law=law, k=k,
               warnings=row["warnings"], air=(truth["lifted_sweep"], truth["lifted_steady"]),
               true=truth["k1_steady"], covered=None, err=math.nan, half=math.nan)
    if np.isfinite(k):
        out.update(covered=any(lo <= v <= hi for v in truths),
                   err=min((math.log(k / v) for v in truths), key=abs),
                   half=0.5 * math.log(hi / lo))
    return out


def summary(outcomes: list[dict], title: str) -> None:
    """Coverage, empties and counts by operating mode and law, printed."""
    lost = [o for o in outcomes if o["status"] == "loss_of_contact"]
    given = [o for o in lost if o["covered"] is not None]
    print(f"\n{title}: {len(outcomes)} passes, {len(lost)} loss_of_contact, "
          f"k1_contact given {len(given)}, covered {sum(o['covered'] for o in given)}, "
          f"empty {len(lost) - len(given)}")
    for key in ("mode", "law"):
        for v in sorted({o[key] for o in lost}):
            g = [o for o in lost if o[key] == v]
            gv = [o for o in g if o["covered"] is not None]
            print(f"  {key} {v:18s}: {len(g):2d} lost, given {len(gv):2d}, covered "
                  f"{sum(o['covered'] for o in gv):2d}, empty {len(g) - len(gv):2d}")
    for o in lost:
        print(f"    {o['law']:6s} {o['mode']:18s} true {o['true'] / 1e6:5.1f} MN/m air "
              f"{100 * o['air'][0]:4.1f}/{100 * o['air'][1]:4.1f} %: k1_contact "
              f"{o['k'] / 1e6:6.1f} err {100 * o['err']:+6.1f} % half {100 * o['half']:5.1f} % "
              f"covered {o['covered']}")


@pytest.fixture(scope="module")
def outcomes(request):
    logs = write_logs(cache_folder(request, "k1-contact-held-out"), held_out_plans())
    rows = analyze_logs([p for p, _ in logs])
    out = [dict(contact_outcome(row, tr), row=row, truth=tr)
           for (_, truth), file_rows in zip(logs, rows, strict=True)
           for row, tr in zip(file_rows, truth, strict=True)]
    summary(out, "k1 through the contact loss, held-out batch (out of sample)")
    return out


@pytest.mark.slow
def test_every_contact_k1_is_covered_or_empty_with_its_reason(outcomes):
    lost = [o for o in outcomes if o["status"] == "loss_of_contact"]
    assert len(lost) >= 10  # the batch does lose contact
    for o in lost:
        if o["covered"] is None:
            assert "does not determine k1" in o["warnings"], o["warnings"]
        else:
            assert o["covered"], (o["mode"], o["law"], o["k"], o["true"], o["err"], o["half"])


@pytest.mark.slow
def test_partial_uplift_on_the_linear_soil_gives_a_contact_k1(outcomes):
    # empty is honest, but the unilateral model does determine k1 where its
    # own law holds and the drum lands every cycle
    pu = [o for o in outcomes if o["status"] == "loss_of_contact" and o["law"] == "linear"
          and o["mode"] == "partial_uplift"]
    assert pu and sum(o["covered"] is not None for o in pu) >= 0.5 * len(pu)


def amplitude_plans() -> list[LogPlan]:
    """Two settings passed in turn on an even linear soil in contact (the
    ratio's truth 1), on the paper's machine at its two settings, logged."""
    rng = np.random.default_rng(SEED + 1)
    m = machine_file("paper_low")
    k = float(rng.uniform(1.5e7, 2.5e7))
    w_op = 1.8 * omega_n3(m, k)
    passes = tuple(PassPlan(k, 0.15, w_op, 4.0, 4.0, t_steady=4.0, unilateral=False,
                            m0r_kgm=s) for s in (1.0, 0.5, 1.0, 0.5))
    return [LogPlan("two_settings", "paper_low", {}, 1.0, 1.0, passes, m0r_settings_kgm=(1.0, 0.5),
                    amplitude_logged=True, seed=7410)]


@pytest.fixture(scope="module")
def two_settings(request):
    logs = write_logs(cache_folder(request, "k1-amplitude-dependence"), amplitude_plans())
    fr = analyze_file(str(logs[0][0]))
    assert fr.status == "read", fr.reason
    return fr, logs[0][1]


@pytest.mark.slow
def test_contact_force_amplitude_is_the_soil_force_at_order_one(two_settings, outcomes):
    fr, truth = two_settings
    errs = []
    for pa, tr in zip(fr.passes, truth, strict=True):
        assert pa.result.status == "ok", pa.result.message
        errs.append(math.log(pa.result.row["contact_force_amplitude_n"]
                             / tr["soil_force_amplitude_n"]))
    given = [(o["row"]["contact_force_amplitude_n"], o["truth"]["soil_force_amplitude_n"])
             for o in outcomes if o["covered"] is not None]
    lost = [math.log(a / b) for a, b in given]
    print(f"\ncontact force amplitude against the simulator's order-1 soil force: in contact "
          f"{' '.join(f'{100 * e:+.1f}' for e in errs)} %; through the contact loss "
          f"{' '.join(f'{100 * e:+.1f}' for e in lost)} %")
    assert max(abs(e) for e in errs) < 0.05
    assert all(np.isfinite(lost)) and max(abs(e) for e in lost) < 0.3


@pytest.mark.slow
def test_two_settings_give_the_soils_amplitude_ratio(two_settings):
    fr, _ = two_settings
    notes = [w for w in fr.warnings if "soil amplitude dependence" in w]
    print("\n" + "\n".join(notes))
    assert len(notes) == 1 and "not matched by position" in notes[0]
    passes = [pa.result for pa in fr.passes]
    (dep,) = amplitude_dependence(passes)
    assert (dep.m0r_low_kgm, dep.m0r_high_kgm, dep.pairs) == (0.5, 1.0, 3)
    # the soil is linear: the ratio's interval covers 1, and the force doubles
    assert dep.ratio_low <= 1.0 <= dep.ratio_high, dep
    assert dep.ratio_high / dep.ratio_low < 1.1
    assert 1.8 < dep.force_high_n / dep.force_low_n < 2.2
