"""The machine as it is: a drum accelerometer on a resonant bracket and a
logger's anti-alias low-pass, against the independent simulator's truth.

Logs from :mod:`.sensor_chain` (the bracket as its own ODE, the low-pass
from its poles, RK4), each written twice: with the sensors' response declared
in the machine file and without. Soft soils (1e7-2e7 N/m on the paper
machine at its low amplitude, 264 rad/s), where the track is most sensitive
to amplitude, and a stiffer one.

Figures printed (``pytest -s``), before (nothing declared, the track's
ends check off) and after: each pass's status and ``k1`` error, the track's
median error and coverage, the pulse evidence's ``k1``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.fit import track_ends
from pipeline.model.sensor_response import butterworth_response, mount_response

from .honesty_batch import LogPlan, PassPlan, cache_folder, covered
from .sensor_chain import FINE_HZ, bracket_system, butterworth_system, rk4_lti, write_chain_logs

BRACKET = (250.0, 10.0)
LOWPASS = (100.0, 4)
SOFT = (1e7, 1.5e7, 2e7)


def _plan(k1, steady_only=False):
    return PassPlan(k1, 0.2, 264.0, 4.0, 4.0, t_steady=10.0, steady_only=steady_only)


BRACKET_PLANS = [LogPlan("bracket", "paper_low", {}, 1.0, 1.0,
                         tuple(_plan(k) for k in (*SOFT, 3e7)), seed=91)]
LOWPASS_PLANS = [LogPlan("lowpass", "paper_low", {}, 1.0, 1.0,
                         (_plan(2e7), _plan(1.5e7, steady_only=True), _plan(3e7)),
                         seed=92, pulse_jitter_s=10e-6)]


@pytest.mark.parametrize("system, closed", [
    (bracket_system(*BRACKET), lambda f: mount_response(f, *BRACKET)),
    (butterworth_system(*LOWPASS), lambda f: butterworth_response(f, *LOWPASS)),
])
def test_independent_chain_reads_the_closed_form(system, closed):
    """The test's own ODEs in steady state against the module's closed form."""
    t = np.arange(int(FINE_HZ)) / FINE_HZ
    for f in (25.0, 42.0):
        y = rk4_lti(system, np.sin(2 * np.pi * f * t), 1.0 / FINE_HZ)
        late = t > 0.5
        z = np.exp(2j * np.pi * f * t[late])
        a = np.linalg.lstsq(np.stack([z.imag, z.real], 1), y[late], rcond=None)[0]
        assert a[0] + 1j * a[1] == pytest.approx(complex(closed(f)), abs=2e-5)


def _analyze(path, truth):
    from pipeline.chain import analyze_file, single_threaded_blas

    single_threaded_blas()
    fr = analyze_file(str(path))
    assert fr.status == "read", fr.reason
    return [(pa.result, tr) for pa, tr in zip(fr.passes, truth, strict=True)]


def _file_warnings(path) -> tuple[str, ...]:
    from pipeline.chain import analyze_file

    return analyze_file(str(path)).warnings


def _track(result, truth):
    tr = result.track
    if tr is None:
        return math.nan, math.nan, 0
    true = np.interp(tr.t_s, truth["track_t_s"], truth["track_k1"])
    have = np.isfinite(tr.k1_n_per_m)
    if not have.any():
        return math.nan, math.nan, 0
    err = np.log(tr.k1_n_per_m[have] / true[have])
    cover = (tr.k1_low_n_per_m[have] <= true[have]) & (true[have] <= tr.k1_high_n_per_m[have])
    return float(np.median(np.abs(err))), float(cover.mean()), int(have.sum())


def _report(label, passes):
    for result, truth in passes:
        ok, err = covered(result.row, truth)
        med, cov, n = _track(result, truth)
        warned = "confounded" in result.row["warnings"]
        print(f"\n{label} k1 {truth['plan']['k1']:.2g}: {result.status} "
              f"({result.row['k1_evidence'] or '-'}), k1 error {100 * err:+.2f} % "
              f"covered {ok}; track median |error| {100 * med:.2f} %, coverage "
              f"{100 * cov:.1f} % of {n}, sweep z {result.row.get('k1_track_sweep_z', math.nan):.1f}, "
              f"systematic {100 * result.row.get('k1_track_systematic', math.nan):.2f} %"
              f"{', warned' if warned else ''}")


@pytest.fixture(scope="module")
def bracket(request):
    return write_chain_logs(cache_folder(request, "sensor-chain"), BRACKET_PLANS,
                            bracket=BRACKET)["bracket"]


@pytest.fixture(scope="module")
def lowpass(request):
    return write_chain_logs(cache_folder(request, "sensor-chain"), LOWPASS_PLANS,
                            lowpass=LOWPASS)["lowpass"]


@pytest.mark.slow
def test_bracket_declared_is_corrected(bracket):
    passes = _analyze(bracket["declared"], bracket["truth"])
    _report("bracket declared:", passes)
    for result, truth in passes:
        ok, _ = covered(result.row, truth)
        med, cov, _ = _track(result, truth)
        assert result.status == "ok" and ok, (truth["plan"]["k1"], result.message)
        assert med <= 0.01 and cov >= 0.9, truth["plan"]["k1"]
        # the declared chain leaves nothing for the track's ends to disagree on
        assert "confounded" not in result.row["warnings"]


@pytest.mark.slow
def test_bracket_undeclared_track_carries_the_disagreement(bracket, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(track_ends, "ENDS_Z", math.inf)
        _report("bracket undeclared, before (ends check off):",
                _analyze(bracket["plain"], bracket["truth"]))
    passes = _analyze(bracket["plain"], bracket["truth"])
    _report("bracket undeclared, after:", passes)
    n_points = n_covered = warned = 0
    for result, truth in passes:
        _, cov, n = _track(result, truth)
        n_points, n_covered = n_points + n, n_covered + cov * n
        assert result.row["warnings"].count("confounded") <= 1  # one warning a pass
        if truth["plan"]["k1"] in SOFT:
            warned += "confounded" in result.row["warnings"]
    assert warned >= 2, "the soft passes' tracks and sweeps disagree beyond their intervals"
    print(f"\nbracket undeclared: track coverage {100 * n_covered / n_points:.1f} % "
          f"of {n_points} points")
    assert n_covered >= 0.9 * n_points


@pytest.mark.slow
def test_lowpass_declared_pulse_evidence(lowpass, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(track_ends, "ENDS_Z", math.inf)
        _report("low-pass undeclared, before:", _analyze(lowpass["plain"], lowpass["truth"]))
    plain = _analyze(lowpass["plain"], lowpass["truth"])
    _report("low-pass undeclared, after:", plain)
    # the low-pass's phase lag reads as a pulse delay, which the file's sweeps
    # measure (pipeline.fit.pulse_delay): named once for the file, confounded
    said = [w for w in _file_warnings(lowpass["plain"]) if "confounded" in w]
    assert len(said) == 1, said
    for result, truth in plain:
        assert result.row["warnings"].count("confounded") <= 1  # one warning a pass at most
        ok, _ = covered(result.row, truth)
        _, cov, _ = _track(result, truth)
        assert result.status != "ok" or (ok and cov >= 0.9), (truth["plan"]["k1"],
                                                              result.message)
    passes = _analyze(lowpass["declared"], lowpass["truth"])
    _report("low-pass declared:", passes)
    for result, truth in passes:
        ok, _ = covered(result.row, truth)
        _, cov, _ = _track(result, truth)
        assert result.status == "ok" and ok, (truth["plan"]["k1"], result.message)
        assert cov >= 0.9, truth["plan"]["k1"]
        if truth["plan"]["steady_only"]:
            assert result.row["k1_evidence"] == "pulse"
