"""``python -m benchmarks.thresholds``: false alarms and misses of the fit's
thresholds on the batches they were set on and on batches drawn after.

Each threshold was set from a simulated batch and judged on the same batch.
Here its decision is counted on that batch (in sample) and on logs drawn
with seeds no earlier batch used (out of sample): the held-out batch of
``tests/physics/test_k1_held_out.py`` (sound passes and the departures the
priors were tuned on, beyond them too), the contact batch of
``tests/physics/test_k1_contact_held_out.py``, and a small batch of real
model departures drawn here (a soil whose stiffness grows with the contact
force, a drum sensor on a bracket resonating at 250 Hz, an amplitude setting
the machine file does not declare).

Every log comes from the independent simulator (``tests/physics/independent.py``)
and is analyzed by ``analyze_file``, the whole chain. The logs are cached
where the tests cache theirs (pytest's cache folder), the rows of each batch
beside them by a hash of the logs and of the pipeline's sources, so a second
run only writes the table. Writes ``benchmarks/thresholds.md`` (``--out``)
and prints it. The thresholds themselves are not changed here.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from pipeline.fit.adequacy import GOF_MIN, GOF_SIGMAS
from pipeline.fit.contactfit import CONTACT_MODEL_STD
from pipeline.fit.track_file import OWN_C1_LOG_SD_MIN, ZETA_LOG_SD_MIN
from pipeline.io.clip import MIN_RAIL_PEAKS
from pipeline.spectral.indicators import DISTORTION_THRESHOLD
from tests.physics import honesty_batch as hb
from tests.physics import test_k1_beyond_priors as beyond
from tests.physics import test_k1_contact_held_out as contact
from tests.physics import test_k1_held_out as held
from tests.physics import test_k1_honesty as honesty
from tests.physics.honesty_analysis import _rows, covered, track_coverage
from tests.physics.sensor_chain import write_chain_logs

from .thresholds_law import law_batches, law_row

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / ".pytest_cache" / "d"
#: The departures batch: seeds no batch in tests/physics uses.
DEPARTURE_SEED = 8821
DEPARTURE_LOG_SEED = 8960
#: A pass whose drum truly left the soil for this share of its steady frames
#: must be found lifted (the distortion's miss).
LIFTED_STEADY = 0.05
#: Row fields the table needs (the cached rows keep these alone).
FIELDS = ("status", "message", "warnings", "k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m",
          "k1_contact_n_per_m", "k1_contact_low_n_per_m", "k1_contact_high_n_per_m",
          "fit_gof_ratio", "fit_gof_limit", "liftoff_fraction", "liftoff_fraction_sweep",
          "zeta1", "operating_mode", "damping_law")


def _pipeline_hash() -> str:
    h = hashlib.sha256()
    for f in sorted((ROOT / "pipeline").rglob("*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _analyzed(name: str, logs: list[tuple[Path, list[dict]]]) -> list[list[dict]]:
    """Per log, per pass: the row's fields, its track coverage and the truth."""
    key = hashlib.sha256((_pipeline_hash() + repr([(str(p.name), len(t)) for p, t in logs])
                          + repr(sorted(p.stat().st_size for p, _ in logs))).encode())
    store = CACHE / name / f"rows-{key.hexdigest()[:16]}.json"
    if store.is_file():
        return json.loads(store.read_text())
    out = []
    for path, truth in logs:
        rows = _rows(str(path))
        assert len(rows) == len(truth), (path.name, len(rows), len(truth))
        out.append([{**{f: row.get(f) for f in FIELDS}, "track": track_coverage(row, tr),
                     "truth": {k: v for k, v in tr.items() if not k.startswith("track_")}}
                    for row, tr in zip(rows, truth, strict=True)])
    store.write_text(json.dumps(out, default=float))
    return out


def _k1_outcome(r: dict) -> tuple[bool, float]:
    return covered({k: (math.nan if r[k] is None else r[k]) for k in
                    ("k1_n_per_m", "k1_low_n_per_m", "k1_high_n_per_m")}, r["truth"])


def _lifted(tr: dict) -> bool:
    return tr["lifted_sweep"] > 0.0 or tr["lifted_steady"] > 0.0


def _num(v) -> float:
    return math.nan if v is None else float(v)


# -- batches ---------------------------------------------------------------------------

def robustness_batch() -> list[dict]:
    """The robustness batch (seed 2026): the gof limit, the contact term, the
    distortion and the zeta floors were set on it."""
    plans = honesty.robustness_plans()
    logs = hb.write_logs(CACHE / "honesty-robustness", plans)
    rows = _analyzed("honesty-robustness", logs)
    return [dict(r, log=lp.name, machine=lp.machine, sound_machine=True, m1_added=0.0,
                 late_pulse=False, rail=False, departure="varying soil"
                 if abs(r["truth"]["plan"]["gradient"]) > 0.05 else "none")
            for lp, file_rows in zip(plans, rows, strict=True) for r in file_rows]


def beyond_batch() -> list[dict]:
    """The beyond-priors batch (seed 4711): the 99.5 % rails first met."""
    plans, _ = beyond.beyond_plans()
    logs = hb.write_logs(CACHE / "honesty-beyond-priors", plans)
    rows = _analyzed("honesty-beyond-priors", logs)
    return [dict(r, log=lp.name, rail=bool(np.isfinite(lp.drum_rail_of_steady_peak)))
            for lp, file_rows in zip(plans, rows, strict=True) for r in file_rows]


def held_out_batch() -> list[dict]:
    plans, z_max = held.held_out_plans()
    logs = hb.write_logs(CACHE / "k1-held-out", plans)
    rows = _analyzed("k1-held-out", logs)
    return [dict(r, log=lp.name, machine=lp.machine, z=z_max[lp.name],
                 sound_machine=z_max[lp.name] <= 2.0, m1_added=r["truth"]["plan"]["m1_added"],
                 late_pulse=bool(np.isfinite(lp.pulse_jitter_s)) and lp.pulse_delay_s > 0,
                 rail=bool(np.isfinite(lp.drum_rail_of_steady_peak)), departure="none",
                 steady_only=r["truth"]["plan"]["steady_only"])
            for lp, file_rows in zip(plans, rows, strict=True) for r in file_rows]


def contact_batch() -> list[dict]:
    plans = contact.held_out_plans()
    logs = hb.write_logs(CACHE / "k1-contact-held-out", plans)
    rows = _analyzed("k1-contact-held-out", logs)
    return [dict(r, log=lp.name) for lp, file_rows in zip(plans, rows, strict=True)
            for r in file_rows]


def departure_plans(seed: int = DEPARTURE_SEED) -> tuple[list, list]:
    """Real model departures, two logs of four passes each, soils and speeds
    drawn as the held-out batch's: a soil stiffening with the contact force
    (``k = k1 (F / W)^0.5``), an amplitude setting 25 % below the machine
    file's, undeclared; and (apart: the sensor chain's simulator) two logs on
    a drum-sensor bracket resonating at 250 Hz, Q 10."""
    rng = np.random.default_rng(seed)
    plans, chain = [], []
    for i, (kind, what) in enumerate((("paper_low", "stiffening soil"),
                                      ("heavy", "stiffening soil"),
                                      ("paper_low", "undeclared setting"),
                                      ("heavy", "undeclared setting"),
                                      ("paper_low", "250 Hz bracket"),
                                      ("heavy", "250 Hz bracket"))):
        m = hb.machine_file(kind)
        fac, _ = beyond._departures(rng, (0.3, 1.0))
        dg, fg = fac.pop("drum_gain"), fac.pop("frame_gain")
        setting = 0.75 * m.m0r_kgm if what == "undeclared setting" else math.nan
        ratio = 0.75 if what == "undeclared setting" else 1.0
        passes = held._passes(rng, hb.ind.TrueRoller.of(m, **fac), ratio, setting, False,
                              False)[:4]
        if what == "stiffening soil":
            passes = tuple(dataclasses.replace(p, soil_extra=(("contact_exponent", 0.5),))
                           for p in passes)
        if what == "250 Hz bracket":
            # the sensor chain's simulator takes plain plans
            passes = tuple(dataclasses.replace(p, m0r_kgm=math.nan) for p in passes)
        lp = hb.LogPlan(f"depart{i:02d}", kind, fac, dg, fg, passes,
                        drum_noise=float(rng.uniform(0.05, 0.5)),
                        lag_s=float(rng.uniform(0.02, 0.06)), seed=DEPARTURE_LOG_SEED + i)
        (chain if what == "250 Hz bracket" else plans).append((lp, what))
    return plans, chain


def departure_batch() -> list[dict]:
    plans, chain = departure_plans()
    logs = hb.write_logs(CACHE / "thresholds-departures", [lp for lp, _ in plans])
    rows = _analyzed("thresholds-departures", logs)
    out = [dict(r, log=lp.name, departure=what)
           for (lp, what), file_rows in zip(plans, rows, strict=True) for r in file_rows]
    clogs = write_chain_logs(CACHE / "thresholds-bracket", [lp for lp, _ in chain],
                             bracket=(250.0, 10.0))
    crows = _analyzed("thresholds-bracket", [(clogs[lp.name]["plain"], clogs[lp.name]["truth"])
                                            for lp, _ in chain])
    out += [dict(r, log=lp.name, departure=what)
            for (lp, what), file_rows in zip(chain, crows, strict=True) for r in file_rows]
    return out


# -- measures --------------------------------------------------------------------------

def _rate(hits: int, n: int) -> str:
    return f"{hits}/{n} ({100 * hits / n:.1f} %)" if n else "none (n 0)"


def _gof_refused(r: dict) -> bool:
    g, lim = _num(r["fit_gof_ratio"]), _num(r["fit_gof_limit"])
    return bool(np.isfinite(g) and np.isfinite(lim) and g > lim)


def _sound(r: dict) -> bool:
    """Inside the model's world and the declared tolerances: the machine
    within two of its default sigmas, no more mass on the drum than its file's,
    no undeclared pulse delay or rail, the drum on the soil, the soil even."""
    return (r.get("sound_machine", False) and r.get("m1_added", 0.0) == 0.0
            and not r.get("late_pulse", False) and not r.get("rail", False)
            and not _lifted(r["truth"]) and r.get("departure", "none") == "none")


def gof(rob, hold, dep) -> dict:
    """False alarm: a sound pass refused by the gof limit. Miss: a pass with a
    real model departure left ``ok`` with its truth outside its interval."""
    def fa(batch):
        sel = [r for r in batch if _sound(r) and np.isfinite(_num(r["fit_gof_ratio"]))]
        return sum(_gof_refused(r) for r in sel), len(sel)

    def miss(sel):
        sel = [r for r in sel if np.isfinite(_num(r["k1_n_per_m"])) or r["status"] == "ok"]
        return sum(r["status"] == "ok" and not _k1_outcome(r)[0] for r in sel), len(sel)

    rob_dep = [r for r in rob if r["departure"] != "none" and not _lifted(r["truth"])]
    ratios = [_num(r["fit_gof_ratio"]) for r in hold if _sound(r)]
    ratios = [g for g in ratios if np.isfinite(g)]
    return dict(fa_in=fa(rob), miss_in=miss(rob_dep), fa_out=fa(hold), miss_out=miss(dep),
                fa_out_all=(sum(_gof_refused(r) for r in hold if not _lifted(r["truth"])
                                and np.isfinite(_num(r["fit_gof_ratio"]))),
                            sum(1 for r in hold if not _lifted(r["truth"])
                                and np.isfinite(_num(r["fit_gof_ratio"])))),
                max_sound=max(ratios) if ratios else math.nan,
                missed=[(r["log"], r["departure"], _k1_outcome(r)[1],
                         0.5 * math.log(_num(r["k1_high_n_per_m"]) / _num(r["k1_low_n_per_m"])),
                         _num(r["fit_gof_ratio"]), _num(r["fit_gof_limit"]))
                        for r in dep if r["status"] == "ok" and not _k1_outcome(r)[0]],
                refused=[(r["log"], r.get("machine", ""), _num(r["fit_gof_ratio"]),
                          _num(r["fit_gof_limit"])) for r in hold
                         if _sound(r) and _gof_refused(r)],
                by_departure={d: miss([r for r in dep if r["departure"] == d])
                              for d in sorted({r["departure"] for r in dep})},
                misfit_by_departure={d: (sum(r["status"] == "model_misfit" for r in dep
                                             if r["departure"] == d),
                                         sum(r["departure"] == d for r in dep))
                                     for d in sorted({r["departure"] for r in dep})})


def _contact(batch) -> tuple[int, int, float]:
    """k1_contact of the loss_of_contact passes: misses (interval off the
    truth), given, and the largest |error| over half-width."""
    given = [r for r in batch if r["status"] == "loss_of_contact"
             and np.isfinite(_num(r["k1_contact_n_per_m"]))]
    miss, worst = 0, 0.0
    for r in given:
        o = contact.contact_outcome({f: _num(r[f]) if f.startswith("k1") else r[f]
                                     for f in FIELDS}, r["truth"])
        miss += not o["covered"]
        worst = max(worst, abs(o["err"]) / o["half"])
    return miss, len(given), worst


def contact_term(rob, cont) -> dict:
    lost = lambda b: [r for r in b if r["status"] == "loss_of_contact"]  # noqa: E731
    empty = lambda b: (sum(not np.isfinite(_num(r["k1_contact_n_per_m"])) for r in lost(b)),  # noqa: E731
                       len(lost(b)))
    return dict(in_=_contact(rob), out=_contact(cont), empty_in=empty(rob), empty_out=empty(cont))


def _judged_lifted(r: dict) -> bool:
    return _num(r["liftoff_fraction"]) > 0 or _num(r["liftoff_fraction_sweep"]) > 0


def distortion(rob, hold, cont) -> dict:
    """False alarm: a pass whose drum never left the soil with lifted frames
    (steady or sweep). Miss: a pass in the air for 5 % of its steady frames
    or more with none judged lifted in steady."""
    def fa(b):
        sel = [r for r in b if not _lifted(r["truth"]) and r["liftoff_fraction"] is not None]
        return sum(_judged_lifted(r) for r in sel), len(sel)

    def miss(b):
        sel = [r for r in b if r["truth"]["lifted_steady"] >= LIFTED_STEADY
               and np.isfinite(_num(r["liftoff_fraction"]))]
        return sum(_num(r["liftoff_fraction"]) == 0 for r in sel), len(sel)

    def pass_miss(b):
        # the pass's verdict: in the air for LIFTED_STEADY of steady, yet not loss_of_contact
        sel = [r for r in b if r["truth"]["lifted_steady"] >= LIFTED_STEADY]
        return sum(r["status"] != "loss_of_contact" for r in sel), len(sel)

    return dict(fa_in=fa(rob), miss_in=miss(rob), fa_out=fa(hold + cont),
                miss_out=miss(hold + cont), pass_in=pass_miss(rob),
                pass_out=pass_miss(hold + cont))


def _zeta_file(batch) -> dict:
    """Per log, the median fitted zeta of its ok passes (the basis's zeta)."""
    out = {}
    for log in {r["log"] for r in batch}:
        z = [_num(r["zeta1"]) for r in batch if r["log"] == log and r["status"] == "ok"]
        z = [v for v in z if np.isfinite(v) and v > 0]
        if z:
            out[log] = float(np.median(z))
    return out


def zeta_floors(rob, hold) -> dict:
    """ZETA_LOG_SD_MIN: miss = a pass's true zeta outside the basis's 95 %
    band (the file's median zeta, log sd at the floor); the held-out batch's
    steady-only passes (the basis in use) by track coverage too.
    OWN_C1_LOG_SD_MIN: miss = a pass refused (model_misfit) whose own fitted
    zeta lies outside its 95 % band at the floor around the truth."""
    def carried(b):
        med = _zeta_file(b)
        sel = [r for r in b if r["log"] in med]
        return sum(abs(math.log(r["truth"]["plan"]["zeta"] / med[r["log"]]))
                   > 1.96 * ZETA_LOG_SD_MIN for r in sel), len(sel)

    def own(b):
        sel = [r for r in b if r["status"] == "model_misfit"
               and np.isfinite(_num(r["zeta1"])) and _num(r["zeta1"]) > 0]
        return sum(abs(math.log(_num(r["zeta1"]) / r["truth"]["plan"]["zeta"]))
                   > 1.96 * OWN_C1_LOG_SD_MIN for r in sel), len(sel)

    so = [r for r in hold if r.get("steady_only")]
    pts = sum(r["track"][0] for r in so)
    cov = sum(r["track"][1] for r in so)
    spread = [abs(math.log(r["truth"]["plan"]["zeta"] / m))
              for b in (hold,) for m_log in [_zeta_file(b)] for r in b
              if r["log"] in m_log for m in [m_log[r["log"]]]]
    return dict(carried_in=carried(rob), carried_out=carried(hold), own_in=own(rob),
                own_out=own(hold), track_pts=(pts - cov, pts), steady_only=len(so),
                spread95=float(np.quantile(spread, 0.95)) / 1.96 if spread else math.nan)


def _clip_warned(r: dict) -> bool:
    return "drum_accel:" in (r["warnings"] or "") and "sensor's rail" in (r["warnings"] or "")


def clipping(rob, bey, hold) -> dict:
    """False alarm: an unclipped log with a rail found in a pass. Miss: a log
    railed at 99.5 % of its steady peak with none found in any pass."""
    def per_log(b, railed):
        logs = sorted({r["log"] for r in b if bool(r.get("rail", False)) == railed})
        hit = [any(_clip_warned(r) for r in b if r["log"] == lg) for lg in logs]
        return (sum(hit) if not railed else sum(not h for h in hit)), len(logs)

    return dict(fa_in=per_log(rob + bey, False), miss_in=per_log(bey, True),
                fa_out=per_log(hold, False), miss_out=per_log(hold, True),
                pass_miss_out=(sum(not _clip_warned(r) for r in hold if r["rail"]),
                               sum(bool(r["rail"]) for r in hold)))


# -- the table ---------------------------------------------------------------------------

def table(res: dict, seconds: float, extra_rows: tuple[str, ...] = ()) -> str:
    g, c, d, z, k = (res[n] for n in ("gof", "contact", "distortion", "zeta", "clip"))
    lines = [
        "# Thresholds in and out of sample",
        "",
        "Written by `python -m benchmarks.thresholds` (issue 28): each threshold's false "
        "alarms and misses on the batch it was set on (in sample) and on batches drawn after "
        "it with new seeds (out of sample). Every log is from the independent simulator "
        "(`tests/physics/independent.py`), analyzed by `analyze_file`. Counts are "
        "`misses/n`. Nothing here changes a threshold.",
        "",
        "Batches: robustness = `tests/physics/test_k1_honesty.py` (seed 2026, 200 passes); "
        "beyond = `test_k1_beyond_priors.py` (4711, 48 passes); held-out = "
        "`test_k1_held_out.py` (8803, 252 passes); contact = `test_k1_contact_held_out.py` "
        "(7301, 18 passes); departures = drawn here (seed 8821: a soil stiffening as "
        "(F/W)^0.5, an m0r 25 % below the file's, undeclared, a 250 Hz Q 10 sensor bracket; "
        "8 passes each). A sound pass: machine within two default sigmas of its file, no "
        "undeclared vibrating mass, pulse delay or rail, the drum on the soil, soil even "
        "along the pass.",
        "",
        "| threshold | value | what it decides | batch tuned on | false alarm in sample | "
        "miss in sample | false alarm out of sample | miss out of sample | verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    gof_fa_out = g["fa_out"][0] / g["fa_out"][1] if g["fa_out"][1] else math.nan
    gof_miss_out = g["miss_out"][0] / g["miss_out"][1] if g["miss_out"][1] else math.nan
    dep = "; ".join(f"{name} {_rate(*v)}" for name, v in g["by_departure"].items())
    mis = "; ".join(f"{name} {v[0]}/{v[1]}" for name, v in g["misfit_by_departure"].items())
    lines.append(
        f"| goodness-of-fit limit (`pipeline/fit/adequacy.py` GOF_MIN, GOF_SIGMAS) | "
        f"max({GOF_MIN:g}, 1 + {GOF_SIGMAS:g} sqrt(2/n_eff)) | a converged sweep fit whose "
        "residuals exceed it is `model_misfit` (interval widened) | robustness: its sound "
        "passes (largest ratio 5.7) | "
        f"{_rate(*g['fa_in'])} sound passes refused | {_rate(*g['miss_in'])} varying-soil "
        f"passes ok and not covered | {_rate(*g['fa_out'])} sound held-out passes refused "
        f"(all held-out passes on the soil: {_rate(*g['fa_out_all'])}; largest sound ratio "
        f"{g['max_sound']:.2f}) | {_rate(*g['miss_out'])} departure passes ok and not covered "
        f"({dep}; refused as model_misfit: {mis}) | "
        + ("holds out of sample" if gof_fa_out <= 0.05 and gof_miss_out <= 0.05 else
           "FAILS out of sample (see notes)") + " |")
    mi, ni, wi = c["in_"]
    mo, no, wo = c["out"]
    lines.append(
        f"| contact fit's model term (`pipeline/fit/contactfit.py` CONTACT_MODEL_STD) | "
        f"{CONTACT_MODEL_STD:g} (log sd) | the width of `k1_contact` through the contact loss "
        "| robustness: its loss_of_contact passes (39/41 covered then) | n/a (a term widens "
        f"an interval, it refuses nothing); left empty {_rate(*c['empty_in'])} | "
        f"{_rate(mi, ni)} not covered, worst error {wi:.2f} half-widths | n/a; left empty "
        f"{_rate(*c['empty_out'])} | {_rate(mo, no)} not covered, worst error {wo:.2f} "
        "half-widths | " + ("holds out of sample" if no and mo / no <= 0.05 else
                            "FAILS out of sample" if no else "not measured") + " |")
    lines.append(
        f"| distortion threshold (`pipeline/spectral/indicators.py` DISTORTION_THRESHOLD) | "
        f"{DISTORTION_THRESHOLD:g} of the static load | a frame is lifted off where the "
        "contact force's non-unit orders exceed it (and the drum's downward peak exceeds "
        "W/m1), for 0.2 s | robustness (the lift-off threshold came with the contact fit) | "
        f"{_rate(*d['fa_in'])} passes on the soil with lifted frames | {_rate(*d['miss_in'])} "
        f"passes >= {100 * LIFTED_STEADY:.0f} % in the air in steady with no steady frame "
        f"found (as passes, not loss_of_contact: {_rate(*d['pass_in'])}) | "
        f"{_rate(*d['fa_out'])} (held-out + contact) | {_rate(*d['miss_out'])} (held-out + "
        f"contact; as passes: {_rate(*d['pass_out'])}) | " + _verdict(d)
        + ("; the steady-frame indicator misses in sample too, the passes' verdict does not"
           if d["miss_in"][0] and not d["pass_in"][0] and not d["pass_out"][0] else "") + " |")
    lines.append(
        f"| zeta floor of a carried basis (`pipeline/fit/track_file.py` ZETA_LOG_SD_MIN) | "
        f"{ZETA_LOG_SD_MIN:g} (log sd) | the uncertainty of c1 on a pass without a sweep "
        "fit of its own (the file's median zeta) | robustness (zeta 0.1-0.3 within a file) | "
        f"n/a | {_rate(*z['carried_in'])} passes with their zeta outside the floor's 95 % "
        f"band | n/a | {_rate(*z['carried_out'])} passes outside the band; steady-only "
        f"passes' track points not covered {_rate(*z['track_pts'])} ({z['steady_only']} "
        f"passes, every one on a log with an undeclared late pulse); the spread needs a log sd "
        f"of {z['spread95']:.2f} for 95 % | "
        + ("the band holds out of sample" if z["carried_out"][1] and z["carried_out"][0]
           / z["carried_out"][1] <= 0.05 else "FAILS out of sample")
        + ("; the steady-only tracks' intervals do NOT hold (cause not isolated; the true zeta "
           "values lie inside the band)" if z["track_pts"][1] and z["track_pts"][0] / z["track_pts"][1]
           > 0.05 else "") + " |")
    lines.append(
        f"| zeta floor of a pass's own unsound sweep (`track_file.py` OWN_C1_LOG_SD_MIN) | "
        f"{OWN_C1_LOG_SD_MIN:g} (log sd) | the uncertainty of c1 from a model_misfit pass's "
        "own sweep, for its track | robustness (such fits found zeta within 10 %) | n/a | "
        f"{_rate(*z['own_in'])} misfit passes with their fitted zeta outside the floor's "
        f"95 % band | n/a | {_rate(*z['own_out'])} | "
        + ("holds out of sample" if z["own_out"][1] and z["own_out"][0] / z["own_out"][1]
           <= 0.05 else "FAILS out of sample" if z["own_out"][1] else "too few to tell")
        + " |")
    lines.append(
        f"| clipping: peaks at one value (`pipeline/io/clip.py` MIN_RAIL_PEAKS, used by "
        f"`pipeline/segment/quality.py`) | {MIN_RAIL_PEAKS} | a channel's extreme value met in "
        "that many separate runs is a rail: its samples are masked as clipped | none "
        "(an argument on peak scatter, module notes); first met by the beyond-priors rails | "
        f"{_rate(*k['fa_in'])} unclipped logs with a rail found (robustness + beyond) | "
        f"{_rate(*k['miss_in'])} railed logs with none found (beyond) | {_rate(*k['fa_out'])} "
        f"unclipped held-out logs | {_rate(*k['miss_out'])} railed held-out logs (passes "
        f"without a rail warning: {_rate(*k['pass_miss_out'])}; the rail sits at 99.5 % of the "
        "log's largest steady peak, which passes of a smaller steady amplitude never reach) | " + _verdict(k) + " |")
    lines += list(extra_rows)
    lines += ["", "The heterogeneity test's threshold (`pipeline/fit/heterogeneity.py`) is set "
              "from a stated false-alarm rate on its own calibration batches and judged on "
              "held-out ones: `benchmarks/heterogeneity_calibration.md`.",
              "", "Details (measured):", ""]
    for log, what, err, half, ratio, lim in g["missed"]:
        lines.append(f"- gof miss: {log} ({what}) ok with error {100 * err:+.1f} %, half-width "
                     f"{100 * half:.1f} %, ratio {ratio:.2f} against the limit {lim:.2f}")
    for log, kind, ratio, lim in g["refused"]:
        lines.append(f"- gof false alarm: {log} ({kind}) sound, ratio {ratio:.2f} against the "
                     f"limit {lim:.2f}")
    if not g["missed"] and not g["refused"]:
        lines.append("- the gof limit: no false alarm on the sound held-out passes and no "
                     "departure pass left ok off its truth")
    lines += ["", f"Run time {seconds:.0f} s (logs and rows cached after the first run).", ""]
    return "\n".join(lines)


def _verdict(m: dict) -> str:
    def frac(v):
        return v[0] / v[1] if v[1] else math.nan
    bad = [n for n in ("fa_out", "miss_out") if frac(m[n]) > 0.05]
    if not m["fa_out"][1] or not m["miss_out"][1]:
        return "partly measured (n 0 on one side)"
    return "holds out of sample" if not bad else "FAILS out of sample: " + ", ".join(
        "false alarms" if b == "fa_out" else "misses" for b in bad)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("thresholds.md"))
    args = ap.parse_args(argv)
    hb_rows = {}
    t0 = time.perf_counter()
    for name, f in (("held-out", held_out_batch), ("departures", departure_batch),
                    ("contact", contact_batch), ("robustness", robustness_batch),
                    ("beyond", beyond_batch)):
        t = time.perf_counter()
        hb_rows[name] = f()
        print(f"{name}: {len(hb_rows[name])} passes, {time.perf_counter() - t:.0f} s",
              flush=True)
    rob, bey, hold = hb_rows["robustness"], hb_rows["beyond"], hb_rows["held-out"]
    dep, cont = hb_rows["departures"], hb_rows["contact"]
    res = dict(gof=gof(rob, hold, dep), contact=contact_term(rob, cont),
               distortion=distortion(rob, hold, cont), zeta=zeta_floors(rob, hold),
               clip=clipping(rob, bey, hold))
    law_in, law_out = law_batches(_analyzed, CACHE)
    extra = (law_row(law_in, law_out, rob, _rate, _k1_outcome),)
    text = table(res, time.perf_counter() - t0, extra)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
