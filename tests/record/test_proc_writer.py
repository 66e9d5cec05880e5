"""The writer in its own process records the same as the writer thread."""

from __future__ import annotations

from pathlib import Path

from chasecam.app.run_sim import RecordRequest, run
from chasecam.app.scenario import load_scenario
from chasecam.record import Recording, RecordOptions


def _record(tmp: Path, process: bool) -> tuple[dict, Recording]:
    req = RecordRequest(tmp, RecordOptions(video="both", wait_when_full=True, process=process))
    run(load_scenario("walk"), 1, 3.0, record=req)
    assert req.recorder is not None
    rec = Recording(req.recorder.folder)
    return rec.summary() or {}, rec


def test_the_writer_process_records_every_message_and_frame_as_the_thread_does(tmp_path):
    a, rec_a = _record(tmp_path / "thread", False)
    b, rec_b = _record(tmp_path / "process", True)
    assert b["clean"] and b["frames"] == a["frames"] == 90
    assert b["channels"] == a["channels"] and b["tlog_packets"] == a["tlog_packets"]
    assert b["dropped_records"] == b["dropped_frames"] == 0
    msgs_a = [(n, m) for n, _, m in rec_a.messages({"tracking/tracks"})]
    msgs_b = [(n, m) for n, _, m in rec_b.messages({"tracking/tracks"})]
    assert len(msgs_b) == len(msgs_a) > 0
    assert repr(msgs_b) == repr(msgs_a)  # the same tracks, bit for bit
