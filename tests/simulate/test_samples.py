"""data_samples/: regenerated bit for bit, readable by the official mcap reader, as the
contract and the truth sidecars say."""

import csv
import hashlib
import io
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader

from pipeline.io.mcap.reader import decoder_factories
from pipeline.io.truth import read_truth
from pipeline.simulate.samples import SAMPLE_NAMES, generate, sample_files

DATA = Path(__file__).resolve().parents[2] / "data_samples"
HAND_MADE = {"README.md", "machines/paper.machine.toml"}
CONTRACT = {
    "/drum/accel": "roller.AccelBlock",
    "/frame/front/accel": "roller.AccelBlock",
    "/frame/rear/accel": "roller.AccelBlock",
    "/vibrator/speed": "roller.SpeedSample",
    "/pass/event": "roller.PassEvent",
    "/vibrator/phase": "roller.PhasePulse",
    "/gnss/fix": "foxglove.LocationFix",
}
FIELDS = {
    "roller.AccelBlock": {"t0_ns", "rate_hz", "samples", "seq"},
    "roller.SpeedSample": {"t_ns", "rpm"},
    "roller.PassEvent": {"t_ns", "pass", "event"},
    "roller.PhasePulse": {"t_ns"},
    "foxglove.LocationFix": {"timestamp", "latitude", "longitude", "altitude",
                             "position_covariance", "position_covariance_type"},
}
MCAPS = [n for n in SAMPLE_NAMES if n != "csv_export"]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _tree(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): _sha(p) for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_one_sample_regenerates_identically(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    generate(a, only=("low_speed",))
    generate(b, only=("low_speed",))
    assert sorted(_tree(a)) == sorted(sample_files("low_speed"))
    assert _tree(a) == _tree(b)


def test_committed_samples_equal_a_fresh_regeneration(tmp_path):
    generate(tmp_path)
    fresh = _tree(tmp_path)
    committed = {k: v for k, v in _tree(DATA).items() if k not in HAND_MADE}
    assert sorted(committed) == sorted(fresh), "stale or missing files in data_samples/"
    differ = [k for k in fresh if fresh[k] != committed[k]]
    assert not differ, f"run `make samples`: {differ} differ from the generator's output"


def test_samples_are_small():
    total = sum(p.stat().st_size for p in DATA.rglob("*") if p.is_file())
    assert total < 20e6


def _fields(msg) -> set[str]:
    if isinstance(msg, dict):
        return set(msg)
    return {f.name for f in msg.DESCRIPTOR.fields}


def _get(msg, key):
    return msg[key] if isinstance(msg, dict) else getattr(msg, key)


def _messages(path: Path, truncated: bool):
    """(topic, schema name, decoded) by the official reader, up to a cut if any."""
    out = []
    with open(path, "rb") as fh:
        if truncated:
            reader = NonSeekingReader(fh, decoder_factories=decoder_factories())
            it = reader.iter_decoded_messages(log_time_order=False)
        else:
            reader = make_reader(fh, decoder_factories=decoder_factories())
            it = reader.iter_decoded_messages()
        try:
            for schema, channel, _, msg in it:
                out.append((channel.topic, schema.name, msg))
        except (EndOfFile, struct.error):
            assert truncated, f"{path.name} is cut short but its truth does not say so"
    return out


@pytest.mark.parametrize("stem", MCAPS)
def test_mcap_samples_follow_the_contract_and_their_truth(stem):
    path = DATA / f"{stem}.mcap"
    truth = read_truth(DATA / f"{stem}.truth.json")
    fmt = truth["file_format"]
    truncated = fmt.get("truncated", False)
    msgs = _messages(path, truncated)
    topics = {t for t, _, _ in msgs}
    assert topics <= set(CONTRACT)
    absent = ({"/pass/event"} if not fmt["pass_markers"] else set()) | (
        set() if truth["sensors"].get("phase_pulse") else {"/vibrator/phase"})
    if "map" not in truth:  # position only in the lot samples
        absent.add("/gnss/fix")
    assert set(CONTRACT) - topics == absent
    pulses = [(_get(m, "t_ns") - truth["t0_ns"]) / 1e9 for t, _, m in msgs
              if t == "/vibrator/phase"]
    if pulses:
        assert pulses == pytest.approx(truth["phase_pulse"]["logged_t_s"], abs=1e-9)
    for topic, schema, msg in msgs:
        assert schema == CONTRACT[topic]
        assert FIELDS[schema] <= _fields(msg), (topic, _fields(msg))
    # encodings and metadata as the truth states
    meta = {}
    with open(path, "rb") as fh:
        try:
            for rec in NonSeekingReader(fh).iter_metadata():
                meta[rec.name] = rec.metadata
        except (EndOfFile, struct.error):
            assert truncated
    assert meta["roller"] == truth["machine"]  # written first, so even a cut log has it
    t0 = truth["t0_ns"]
    rate = truth["sensors"]["accel_rate_hz"]
    drum = [m for t, _, m in msgs if t == "/drum/accel"]
    assert all(_get(m, "rate_hz") == rate for m in drum)
    assert _get(drum[0], "t0_ns") == t0
    end_s = max((_get(m, "t0_ns") - t0) / 1e9 + len(_get(m, "samples")) / rate for m in drum)
    assert end_s == pytest.approx(truth["duration_s"], abs=1.5 / rate if not truncated else 0.11)
    events = [(_get(m, "pass"), _get(m, "event"), (_get(m, "t_ns") - t0) / 1e9)
              for t, _, m in msgs if t == "/pass/event"]
    want = []
    for p in truth["passes"]:
        want.append((p["index"], "start", p["t_start_s"]))
        if not p.get("incomplete"):
            want.append((p["index"], "end", p["t_end_s"]))
    if fmt["pass_markers"]:
        assert [(a, b) for a, b, _ in events] == [(a, b) for a, b, _ in want]
        assert [c for _, _, c in events] == pytest.approx([c for _, _, c in want])


def test_power_loss_log_ends_inside_the_second_pass():
    truth = read_truth(DATA / "power_loss.truth.json")
    p2 = truth["passes"][1]
    assert p2["expected_status"] == "incomplete" and p2["incomplete"]
    assert p2["steady_s"][0] < truth["complete_until_s"] < p2["planned_t_end_s"]
    data = (DATA / "power_loss.mcap").read_bytes()
    assert len(data) == truth["cut_at_byte"] < truth["uncut_size_bytes"]
    with pytest.raises(Exception):  # noqa: B017 - the seeking reader needs the summary
        list(make_reader(io.BytesIO(data)).iter_messages())


def test_dropped_block_leaves_a_gap_in_seq():
    msgs = _messages(DATA / "paper_compaction_run.mcap", truncated=False)
    seqs = [_get(m, "seq") for t, _, m in msgs if t == "/frame/rear/accel"]
    gaps = [b - a for a, b in zip(seqs, seqs[1:], strict=False) if b - a != 1]
    assert gaps == [2]
    drum = [m for t, _, m in msgs if t == "/drum/accel"]
    nulls = sum(1 for m in drum for v in _get(m, "samples") if v is None)
    assert nulls == len(read_truth(DATA / "paper_compaction_run.truth.json")
                        ["sensors"]["nan_samples"])


def test_statuses_cover_the_contract_cases():
    statuses = {read_truth(DATA / f"{n}.truth.json")["passes"][i]["expected_status"]
                for n in SAMPLE_NAMES
                for i in range(read_truth(DATA / f"{n}.truth.json")["pass_count"])}
    assert statuses == {"ok", "not_identifiable", "loss_of_contact", "incomplete",
                        "model_misfit"}
    evidence = {p["k1_evidence"] for n in SAMPLE_NAMES
                for p in read_truth(DATA / f"{n}.truth.json")["passes"]}
    assert {"sweep", "pulse"} <= evidence  # contract v2: a pass without a sweep, with the pulse
    spot, gradient = read_truth(DATA / "soft_spot.truth.json")["passes"]
    k1 = np.asarray(spot["k1_track"]["k1_n_per_m"])
    low = np.asarray(spot["k1_track"]["x_m"])[k1 < 0.8 * spot["k1_n_per_m"]]
    assert k1.min() == pytest.approx(0.6 * spot["k1_n_per_m"])
    step_m = spot["k1_track"]["step_s"] * spot["k1_track"]["travel_speed_m_s"]
    # 3 m at half depth, to the track's spacing at each end
    assert 3.0 - 2 * step_m - 1e-6 <= low.max() - low.min() <= 3.0
    lo, hi = gradient["k1_at_crossings_n_per_m"]
    assert hi / lo > 1.2 and gradient["expected_status"] == "model_misfit"
    liftoff = read_truth(DATA / "liftoff.truth.json")
    assert [p["lifts_off"] for p in liftoff["passes"]] == [False, True]
    paper = read_truth(DATA / "paper_compaction_run.truth.json")
    assert [p["k1_n_per_m"] for p in paper["passes"]] == [1e7, 2e7, 4e7, 6e7]
    assert paper["linear_contact"] and all(p["omega_op_over_omega_n3"] > 1.5
                                           for p in paper["passes"])


def test_csv_export_has_the_contract_columns():
    truth = read_truth(DATA / "csv_export.truth.json")
    with open(DATA / "csv_export.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time_s", "drum_accel_mps2", "frame_front_accel_mps2",
                       "frame_rear_accel_mps2", "vibrator_rpm", "pass"]
    body = rows[1:]
    assert len(body) == round(truth["duration_s"] * truth["sensors"]["accel_rate_hz"])
    rpm_rows = sum(1 for r in body if r[4] != "")
    assert rpm_rows == pytest.approx(truth["duration_s"] * truth["sensors"]["speed_rate_hz"],
                                     abs=1)
    assert {r[5] for r in body} == {"0", "1", "2"}
    first_in_pass = next(float(r[0]) for r in body if r[5] == "1")
    assert first_in_pass == pytest.approx(truth["passes"][0]["t_start_s"])
    assert (DATA / "csv_export.machine.toml").is_file()
