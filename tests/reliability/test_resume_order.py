"""A run interrupted with several workers keeps its inputs' order when resumed.

With several workers the inputs that finish first need not be the first ones;
the site's manifest keeps the places of those not run, so that ``--resume``
gives the tables of the uninterrupted run (``test_faults`` checks the bytes
on a real interrupted run)."""

from __future__ import annotations

from types import SimpleNamespace

from pipeline.batch_site import site_inputs
from pipeline.site import store
from pipeline.site.build import _with_pending


def _read(sha: str) -> dict:
    return {"sha256": sha, "source": f"{sha}.mcap", "path": f"logs/{sha}.mcap", "files": []}


def test_pending_inputs_keep_their_places_among_the_finished_ones():
    # b finished, a and c did not: the manifest keeps a before b, c after
    got = _with_pending([_read("b")], [(0, "a", "logs/a.mcap"), (2, "c", "logs/c.mcap")],
                        ["a", "b", "c"])
    assert [(i["sha256"], bool(i.get("pending"))) for i in got] == [
        ("a", True), ("b", False), ("c", True)]
    # a run that finished keeps its manifest as it was
    assert _with_pending([_read("a"), _read("b")], [], ["a", "b"]) == [_read("a"), _read("b")]


def test_resume_takes_the_interrupted_runs_order_and_drops_places_not_given(tmp_path):
    inputs = _with_pending([_read("b")], [(0, "a", "logs/a.mcap"), (2, "c", "logs/c.mcap")],
                           ["a", "b", "c"])
    store.write_manifest(tmp_path, inputs, None)
    args = SimpleNamespace(resume=True)
    paths, shas, dup = site_inputs(args, tmp_path, ["logs/a.mcap", "logs/b.mcap", "logs/c.mcap"],
                                   ["a", "b", "c"])
    assert shas == ["a", "b", "c"] and dup == []
    # given without a: its place is dropped, b (stored) first, then c
    paths, shas, _ = site_inputs(args, tmp_path, ["logs/c.mcap", "logs/b.mcap"], ["c", "b"])
    assert shas == ["b", "c"]
