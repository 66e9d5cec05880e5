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


def test_a_live_recording_in_a_process_keeps_its_first_frames(tmp_path):
    """As `fly --record` records (never waits for the disk, frames paced at 30 fps): the
    writer process is writing before the first frame, so none is lost to its start (its
    imports took 1–3 s, and 4–16 frames of every recording were dropped)."""
    import time

    t0 = time.perf_counter()

    def paced(frame):  # type: ignore[no-untyped-def]
        wait = t0 + frame.stamp_s - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        return frame

    run(load_scenario("walk"), 1, 0.5)  # compiled first, so the first frames come at once
    req = RecordRequest(tmp_path, RecordOptions(video="jpeg", wait_when_full=False, process=True))
    t0 = time.perf_counter()
    run(load_scenario("walk"), 1, 3.0, record=req, frame_filter=paced)
    assert req.recorder is not None
    s = Recording(req.recorder.folder).summary() or {}
    assert s["frames"] == 90 and s["dropped_frames"] == 0, s
