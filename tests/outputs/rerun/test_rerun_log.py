"""The .rrd of an input, read back with the SDK's chunk reader and checked by the CLI."""

from __future__ import annotations

import errno
import io
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from pipeline.outputs.rerun import log as rerun_log
from pipeline.outputs.rerun.log import stream_rrd, write_rrd
from pipeline.outputs.viewer_data import CHASSIS_HEIGHT_M, DRUM_RADIUS_M
from pipeline.results.file import FileResult
from tests.outputs import synthetic

RERUN = Path(sys.executable).with_name("rerun")
TABS = {"Overview", "Spectrograms", "Response curves", "Compaction"}
#: Bound against a hang of one write (s); never a speed assertion.
HANG_BOUND_S = 120.0


def read_entity(path, entity, static=False):
    """Concatenated record batches of one entity (pyarrow dicts)."""
    chunks = rr.chunk.RrdReader(str(path)).stream().filter(
        content=entity, is_static=static).to_chunks()
    out: dict[str, list] = {}
    for c in chunks:
        d = c.to_record_batch().to_pydict()
        for k, v in d.items():
            out.setdefault(k, []).extend(v)
    return out


def entity_paths(path):
    return {str(c.entity_path) for c in rr.chunk.RrdReader(str(path)).stream().to_chunks()}


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, file_result):
    rr.set_strict_mode(True)  # a wrong keyword raises instead of dropping the call
    p = tmp_path_factory.mktemp("rrd") / "synthetic.rrd"
    write_rrd(p, file_result)
    return p


def _seconds(col):
    return np.array([v.total_seconds() if hasattr(v, "total_seconds") else v / 1e9
                     for v in col])


def blueprint_names(path) -> set[str]:
    """Display names of the embedded blueprint's views and containers (tabs)."""
    reader = rr.chunk.RrdReader(str(path))
    names: set[str] = set()
    for store in reader.blueprints():
        for c in reader.stream(store=store).to_chunks():
            for k, v in c.to_record_batch().to_pydict().items():
                if k.endswith(":display_name"):
                    names.update(x[0] for x in v if x)
    return names


def check_whole_with_default_blueprint(path) -> None:
    """One recording the CLI verifies, opening on the project's blueprint as its default."""
    r = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    reader = rr.chunk.RrdReader(str(path))
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    assert TABS <= blueprint_names(path), blueprint_names(path)
    shown = subprocess.run([str(RERUN), "rrd", "print", str(path)], capture_output=True,
                           text=True, timeout=120).stdout
    commands = [ln for ln in shown.splitlines() if ln.startswith("BlueprintActivationCommand")]
    # the default (a user's own layout is not overridden), as Rerun's save() sends it
    assert len(commands) == 1 and "make_default: true" in commands[0], commands


def test_verify_and_layout(rrd):
    check_whole_with_default_blueprint(rrd)
    assert list(Path(rrd).parent.glob(".*tmp")) == []  # no temporary file left behind


def test_entities_present(rrd):
    paths = entity_paths(rrd)
    expected = {
        "/accel/drum", "/accel/front", "/accel/rear", "/speed/pickup", "/speed/omega",
        "/speed/omega_high", "/speed/omega_low", "/amplitude/drum_x1_mm",
        "/amplitude/chassis_x_mm", "/amplitude/chassis_phi_mrad", "/indicators/cmv",
        "/indicators/rmv", "/indicators/ccv", "/indicators/liftoff",
        "/response/a1_measured_mm", "/response/a1_model_mm", "/compaction/k1_mn_per_m",
        "/compaction/k1_low_mn_per_m", "/compaction/k1_high_mn_per_m",
        "/spectrogram/drum_accel/image", "/spectrogram/drum_accel/orders",
        "/spectrogram/drum_accel/passes", "/roller/drum", "/roller/chassis", "/roller/mount",
        "/roller/tyre", "/roller/eccentric", "/roller/ground", "/roller/caption", "/log",
        "/response_plot/pass_1/model_run_up", "/response_plot/pass_1/model_run_down",
        "/response_plot/pass_1/steady_state", "/response_plot/pass_1/measured_run_up",
        "/response_plot/pass_1/natural_frequencies", "/response_plot/pass_2/measured_run_down",
        "/response_plot/pass_1/legend", "/roller/labels", "/passes",
    }
    assert expected <= paths, expected - paths
    # pass 2 has no k1: nothing claims a model for it
    assert not {p for p in paths if p.startswith("/response_plot/pass_2/")
                and ("model" in p or "steady" in p)}


def test_raw_signal_values_and_counts(rrd, file_result):
    d = read_entity(rrd, "/accel/drum")
    values = np.array([v[0] for v in d["Scalars:scalars"]])
    trace = file_result.trace("drum_accel")
    assert trace.decimation == 1
    assert values.size == trace.values.size
    np.testing.assert_allclose(values, trace.values)
    np.testing.assert_allclose(_seconds(d[rerun_log.TIMELINE]), trace.t_s, atol=1e-9)


def test_compaction_matches_table(rrd, file_result):
    d = read_entity(rrd, "/compaction/k1_mn_per_m")
    k1 = np.array([v[0] for v in d["Scalars:scalars"]])
    rows = [p.result.row for p in file_result.passes]
    assert k1.size == len(rows)
    assert k1[0] == pytest.approx(rows[0]["k1_n_per_m"] / 1e6)
    assert np.isnan(k1[1])  # the pass without k1 shows none


def test_text_log_has_statuses_and_warnings(rrd):
    d = read_entity(rrd, "/log")
    texts = [t[0] for t in d["TextLog:text"]]
    assert any(t.startswith("pass 1: ok") and "20.0 MN/m" in t for t in texts)
    assert any(t.startswith("pass 2: not_identifiable — sweep too fast") for t in texts)
    assert any("3 samples clipped" in t for t in texts)
    t = _seconds(d[rerun_log.TIMELINE])
    assert np.all(np.diff(t) >= 0)


def test_animation_follows_the_exact_drum_motion(rrd, file_result):
    """The drawn drum centre, divided by the stated factor, is the simulated x1(t)."""
    d = read_entity(rrd, "/roller/drum")
    t = _seconds(d[rerun_log.TIMELINE])
    centre_y = np.array([-np.mean(np.array(s[0])[:-1, 1]) for s in d["LineStrips2D:strips"]])
    caption = read_entity(rrd, "/roller/caption", static=True)["TextDocument:text"][0][0]
    factor = float(caption.split("exaggerated x")[1].split(";")[0])
    x1_drawn = (centre_y - DRUM_RADIUS_M) / factor
    ts, _, _, resp, starts, _ = synthetic.simulate()
    steady = (t > starts[0] + 5) & (t < starts[0] + 7.5)  # transients gone, omega constant
    x1_true = np.interp(t[steady], ts, resp.q[:, 0])
    amp = np.max(np.abs(x1_true))
    assert amp > 1e-4
    # frames at 100 Hz, exact motion; order-1 model of it within 3 % of its amplitude
    assert np.max(np.abs(x1_drawn[steady] - x1_true)) < 0.03 * amp
    ch = read_entity(rrd, "/roller/chassis")
    assert len(ch["LineStrips2D:strips"]) == t.size
    rear, front = np.array(ch["LineStrips2D:strips"][0][0])
    assert rear[0] == -2.0 and front[0] == 1.0  # C to I3 = b, C to I2 = a (paper machine)
    assert abs(-front[1] - CHASSIS_HEIGHT_M) < 0.5


def test_failed_input_gets_a_recording_with_its_reason(tmp_path):
    fr = FileResult(source="bad.mcap", path="bad.mcap", sha256="", status="failed",
                    reason="bad.mcap: not an MCAP file")
    p = tmp_path / "bad.rrd"
    write_rrd(p, fr)
    texts = [t[0] for t in read_entity(p, "/log")["TextLog:text"]]
    assert texts == ["bad.mcap: cannot be read: bad.mcap: not an MCAP file"]


def test_long_channels_are_enveloped(tmp_path):
    fr = synthetic.build(n_passes=1)
    import dataclasses

    from pipeline.outputs.viewer_data import channel_trace

    ch_vals = np.sin(np.arange(1_000_000) * 0.01).astype(np.float32)
    from pipeline.recording import Channel

    ch = Channel("drum_accel", 0.0, 1000.0, ch_vals, np.zeros(ch_vals.size, np.uint8))
    tr = channel_trace(ch)
    fr = dataclasses.replace(fr, traces=(tr,))
    p = tmp_path / "long.rrd"
    write_rrd(p, fr)
    d = read_entity(p, "/accel/drum")
    assert tr.decimation > 1
    assert len(d["Scalars:scalars"]) == tr.values.size <= 400_000
    assert max(v[0] for v in d["Scalars:scalars"]) == pytest.approx(1.0, abs=1e-6)


def _no_pipe_name(monkeypatch):
    monkeypatch.setattr(rerun_log, "_fd_dir", lambda: None)


def test_without_a_pipe_name_the_recording_comes_from_memory(tmp_path, file_result,
                                                            monkeypatch):
    """Where the pipe cannot be named (no /dev/fd) the same recording is written at the end."""
    _no_pipe_name(monkeypatch)
    p = tmp_path / "mem.rrd"
    write_rrd(p, file_result)
    check_whole_with_default_blueprint(p)
    trace = file_result.trace("drum_accel")
    d = read_entity(p, "/accel/drum")
    np.testing.assert_allclose([v[0] for v in d["Scalars:scalars"]], trace.values)
    assert "/roller/drum" in entity_paths(p)


class FillingFile(io.RawIOBase):
    """A file on a disk that fills up after ``room`` bytes: the rest fails with ``code``."""

    def __init__(self, room: int, code: int = errno.ENOSPC):
        self.room, self.code, self.kept, self.refused = room, code, bytearray(), 0

    def writable(self) -> bool:
        return True

    def write(self, data) -> int:
        free = self.room - len(self.kept)
        if len(data) > free:
            self.kept += bytes(data[:max(free, 0)])
            self.refused += 1
            raise OSError(self.code, os.strerror(self.code))
        self.kept += bytes(data)
        return len(data)


def run_bounded(fn, *args):
    """Run ``fn(*args)`` in a thread; returns what it raised (None if nothing), fails on a hang."""
    raised: list[BaseException | None] = [None]

    def run():
        try:
            fn(*args)
        except BaseException as err:  # noqa: BLE001 - handed to the test
            raised[0] = err

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(HANG_BOUND_S)
    assert not t.is_alive(), f"no answer within {HANG_BOUND_S:g} s (a hang)"
    return raised[0]


@pytest.mark.parametrize("pipe", [True, False], ids=["pipe", "memory"])
@pytest.mark.parametrize("room", [0, 200_000])
def test_a_failed_write_raises_the_system_error(file_result, monkeypatch, pipe, room):
    """The disk filling up at the start or part-way: our write raises, Rerun does not block."""
    if not pipe:
        _no_pipe_name(monkeypatch)
    fh = FillingFile(room)
    err = run_bounded(stream_rrd, fh, file_result)
    assert isinstance(err, OSError) and err.errno == errno.ENOSPC, err
    assert len(fh.kept) == room and fh.refused == 1  # nothing written after the failure


class FailingWrites:
    """``fh`` whose writes fail with ``code`` once 100 kB went through."""

    def __init__(self, fh, code: int):
        self.fh, self.code, self.n = fh, code, 0

    def write(self, data) -> int:
        if self.n + len(data) > 100_000:
            raise OSError(self.code, os.strerror(self.code))
        self.n += len(data)
        return self.fh.write(data)


def test_a_failed_write_leaves_the_file_as_it_was(tmp_path, file_result, monkeypatch):
    p = tmp_path / "synthetic.rrd"
    p.write_bytes(b"earlier recording")
    monkeypatch.setattr(rerun_log, "stream_rrd",
                        lambda fh, fr, sweeps=None: stream_rrd(FailingWrites(fh, errno.EFBIG), fr,
                                                                  sweeps))
    err = run_bounded(write_rrd, p, file_result)
    assert isinstance(err, OSError) and err.errno == errno.EFBIG, err
    assert err.filename == str(p)  # the file asked for, not the hidden temporary one
    assert p.read_bytes() == b"earlier recording"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["synthetic.rrd"]



def test_thinned_series_keep_extremes_events_and_gaps():
    from pipeline.outputs.rerun.log import thin_minmax

    t = np.arange(0.0, 60.0, 0.01)  # 100 Hz frames
    v = 264.0 * np.clip(t / 3.0, 0.0, 1.0)  # a 3 s run-up, then steady
    v[2000:2300] = np.nan  # 3 s gap (vibration off)
    v[4321] = 300.0  # one-frame event
    tt, vv = thin_minmax(t, v)
    assert vv.size < t.size / 4  # 20 points per second instead of 100
    assert np.all(np.diff(tt) > 0)
    assert 300.0 in vv and np.nanmax(vv) == 300.0
    gap = (tt >= 20.0) & (tt < 23.0)
    assert gap.any() and np.all(np.isnan(vv[gap]))  # the gap is still a gap
    ok = np.isfinite(vv) & (vv != 300.0)
    # every kept point lies on the original line, at its own time
    assert np.allclose(vv[ok], np.interp(tt[ok], t, np.nan_to_num(v)))
    assert vv[0] == 0.0 and tt[-1] == t[-1]


def test_recording_is_named_after_its_input_and_its_timeline_says_what_it_holds(rrd):
    props = read_entity(rrd, "/__properties", static=True)
    assert props["RecordingInfo:name"] == [["synthetic.mcap"]]  # the input's file name
    assert rerun_log.TIMELINE == "time_since_first_sample"
    d = read_entity(rrd, "/accel/drum")
    assert rerun_log.TIMELINE in d


def test_pass_values_are_queryable_in_table_units(rrd, file_result):
    d = read_entity(rrd, "/passes")
    t = _seconds(d[rerun_log.TIMELINE])
    order = np.argsort(t, kind="stable")  # chunks come back in no fixed order
    cols = {k.split(":")[-1]: [v[i][0] for i in order] for k, v in d.items()
            if k != rerun_log.TIMELINE and not k.startswith("rerun.")}
    # the one timeline: no wall-clock time of writing in the recording
    assert {k for k in d if "time" in k and k not in ("t_start_s", "t_end_s")} == {
        rerun_log.TIMELINE}
    rows = [p.result.row for p in file_result.passes]
    assert cols["pass"] == [1, 2]
    assert cols["status"] == ["ok", "not_identifiable"]
    assert cols["k1_n_per_m"][0] == pytest.approx(rows[0]["k1_n_per_m"])  # N/m, as in passes.csv
    assert np.isnan(cols["k1_n_per_m"][1])
    np.testing.assert_allclose(t[order], [p.window.t_start_s for p in file_result.passes])


def test_time_series_views_open_on_their_own_recording():
    """No view's time range is fixed in seconds: with every recording of a run in
    one viewer (one blueprint per application), a fixed range of one file would
    open every other file on it; unbounded, each opens on its own data."""
    from pipeline.outputs.rerun.layout import _series

    axis = _series("/accel", "accelerations").properties["TimeAxis"]
    assert axis.view_range.as_arrow_array().to_pylist() == [{"start": None, "end": None}]
    assert axis.link.as_arrow_array().to_pylist() == [1]  # independent of the global axis


def _rows(path, entity):
    """An entity's rows as text (NaN equal to NaN), sorted, Rerun's row ids left out."""
    tables = read_entity(path, entity)
    keys = sorted(k for k in tables if "RowId" not in k)
    return sorted(map(repr, zip(*(tables[k] for k in keys), strict=True)))


def _static_rows(path, entity):
    tables = read_entity(path, entity, static=True)
    keys = sorted(k for k in tables if "RowId" not in k)
    return sorted(map(repr, zip(*(tables[k] for k in keys), strict=True)))


def _columns(fr):
    from pipeline.outputs.pass_view import overlay_columns

    return overlay_columns(fr.spectrograms)


def test_passes_slimmed_during_the_analysis_draw_the_same(tmp_path, file_result):
    """The analysis keeps each pass's view and drops its excitation, chassis
    motion and indicators (:func:`pipeline.outputs.pass_view.slim_pass`): the
    recording draws the same series, order lines, response plots and
    animation as from the whole passes."""
    import dataclasses

    from pipeline.outputs.pass_view import animation_rate, slim_pass

    rate = animation_rate(sum(p.window.duration_s for p in file_result.passes))
    drawing = {"columns": _columns(file_result)}
    slim, views = zip(*(slim_pass(p, rate, **drawing) for p in file_result.passes), strict=True)
    assert all(p.excitation is None and p.chassis is None and p.indicators is None
               for p in slim)
    slimmed = dataclasses.replace(file_result, passes=tuple(slim), views=tuple(views))
    whole, thin = tmp_path / "whole.rrd", tmp_path / "slim.rrd"
    write_rrd(whole, file_result)
    write_rrd(thin, slimmed)
    for entity in ("/amplitude/drum_x1_mm", "/amplitude/chassis_phi_mrad", "/indicators/cmv",
                   "/indicators/liftoff", "/roller/drum", "/roller/eccentric", "/speed/omega",
                   "/speed/omega_low", "/response/a1_model_mm", "/response/a1_measured_mm"):
        assert _rows(thin, entity) == _rows(whole, entity), entity
    for sp in file_result.spectrograms:
        entity = f"/spectrogram/{sp.channel}/orders"
        assert _static_rows(thin, entity) == _static_rows(whole, entity), entity
    assert _rows(whole, "/roller/drum")  # the animation is there at all
    assert _rows(whole, "/speed/omega")
