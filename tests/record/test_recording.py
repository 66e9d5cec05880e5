"""A recorded simulated chase: the .tlog, the MCAP, replay and score against the live run.

One run of ``chasecam sim --scenario walk --duration 20 --seed 1 --record D --json m``
(module fixture) with counters on the companion's link and the bus, then every check
against it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.app import run_sim
from chasecam.app.cli import main
from chasecam.app.cmd_logs import describe
from chasecam.app.cmd_score import WALL_FIELDS, score_recording
from chasecam.bus import Bus
from chasecam.companion.replay import diff, recorded_config, recorded_outputs, replay
from chasecam.link.link import MavLinkCore
from chasecam.msgs import topics as T
from chasecam.record import Recording, find_recordings


def _types(parser: mavlink.MAVLink, data: bytes, into: Counter[str]) -> None:
    for m in parser.parse_buffer(data) or []:
        if m.get_type() != "BAD_DATA":
            into[m.get_type()] += 1


@dataclasses.dataclass
class Run:
    folder: Path
    metrics: dict
    bus: Bus
    received: Counter[str]
    sent: Counter[str]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    out = tmp_path_factory.mktemp("rec")
    buses: list[Bus] = []
    received: Counter[str] = Counter()
    sent: Counter[str] = Counter()
    rx = mavlink.MAVLink(None)
    tx = mavlink.MAVLink(None)
    receive, drain = MavLinkCore.receive, MavLinkCore.drain_packets

    class CountingBus(Bus):
        def __init__(self) -> None:
            super().__init__()
            buses.append(self)

    def counting_receive(self: MavLinkCore, data: bytes) -> None:
        _types(rx, data, received)
        receive(self, data)

    def counting_drain(self: MavLinkCore) -> list[bytes]:
        packets = drain(self)
        for p in packets:
            _types(tx, p, sent)
        return packets

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_sim, "Bus", CountingBus)
        mp.setattr(MavLinkCore, "receive", counting_receive)
        mp.setattr(MavLinkCore, "drain_packets", counting_drain)
        args = ["sim", "--scenario", "walk", "--duration", "20", "--seed", "1", "--quiet"]
        assert main([*args, "--record", str(out), "--json", str(out / "m.json")]) == 0
    (folder,) = find_recordings(out)
    metrics = json.loads((out / "m.json").read_text())
    return Run(folder, metrics, buses[0], received, sent)


def test_mavlogdump_lists_the_same_message_counts_as_chasecam_sent_and_received(run: Run) -> None:
    mavlogdump = Path(sys.executable).with_name("mavlogdump.py")
    proc = subprocess.run(
        [sys.executable, str(mavlogdump), "--format", "json", str(run.folder / "flight.tlog")],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    dumped = Counter(
        json.loads(line)["meta"]["type"]
        for line in proc.stdout.splitlines()
        if line.startswith("{")
    )
    assert dumped == run.received + run.sent
    assert dumped["SET_POSITION_TARGET_GLOBAL_INT"] == run.sent["SET_POSITION_TARGET_GLOBAL_INT"]
    assert run.sent["SET_POSITION_TARGET_GLOBAL_INT"] > 100
    assert dumped["ATTITUDE"] > 500


def test_the_mcap_reader_opens_the_file_every_channel_has_a_schema_and_counts_match_the_bus(
    run: Run,
) -> None:
    counts: Counter[str] = Counter()
    with open(run.folder / "bus-0000.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
            assert channel.message_encoding == "json"
        for _, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            json.loads(message.data)
    bus = dict(run.bus.counts)
    frames = bus.pop(T.FRAME.name)
    assert counts[T.FRAME.name] == frames  # as references to the video
    assert {k: counts[k] for k in bus} == bus
    assert counts[T.TRACKS.name] == 600 and counts[T.TRUTH_WORLD.name] > 0
    assert set(counts) - set(run.bus.counts) == {"replay/input"}
    assert summary.statistics.message_count == sum(counts.values())


def test_replay_with_the_same_config_reproduces_track_ids_and_positions_bit_for_bit(
    run: Run,
) -> None:
    rec = Recording(run.folder)
    recorded = recorded_outputs(rec)
    replayed = replay(rec)
    assert replayed.missing_frames == 0 and replayed.frames == 600
    assert len(replayed.tracks) == len(recorded.tracks) == 600
    subject_ids = set()
    for a, b in zip(recorded.tracks, replayed.tracks, strict=True):
        assert a.stamp_s == b.stamp_s
        assert [t.track_id for t in a.tracks] == [t.track_id for t in b.tracks]
        for ta, tb in zip(a.tracks, b.tracks, strict=True):
            assert ta.state.tobytes() == tb.state.tobytes()
            assert ta.cov.tobytes() == tb.cov.tobytes()
            assert (ta.status, ta.is_subject) == (tb.status, tb.is_subject)
        if b.subject() is not None:
            subject_ids.add(b.subject().track_id)
    assert subject_ids == {1}  # a chase, not an empty sky
    assert [s.pos_ned_m.tobytes() for s in recorded.setpoints] == [
        s.pos_ned_m.tobytes() for s in replayed.setpoints
    ]
    assert diff(recorded, replayed)[0].startswith("tracks: identical")


def test_replay_with_another_config_says_what_changed(run: Run) -> None:
    rec = Recording(run.folder)
    cfg = recorded_config(rec)
    cfg = dataclasses.replace(cfg, chase=dataclasses.replace(cfg.chase, altitude_m=14.0))
    lines = diff(recorded_outputs(rec), replay(rec, cfg))
    assert any(line.startswith("setpoints:") and "differs" in line for line in lines)


def test_score_recomputes_the_live_runs_metrics_from_the_recording(run: Run) -> None:
    scored = score_recording(run.folder)
    assert set(scored) == set(run.metrics)
    for k in run.metrics:
        if k in WALL_FIELDS:
            continue
        same_nan = isinstance(scored[k], float) and math.isnan(scored[k])
        assert scored[k] == run.metrics[k] or (same_nan and math.isnan(run.metrics[k])), k
    assert scored["in_frame_pct"] > 90 and scored["geolocation_rmse_m"] > 0


def test_score_on_the_command_line_prints_the_metrics(
    run: Run, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["score", str(run.folder)]) == 0
    out = capsys.readouterr().out
    shown = re.search(r"^\s+in_frame_pct\s+(\S+)$", out, re.M)  # columns widen with names
    assert shown is not None and float(shown.group(1)) == run.metrics["in_frame_pct"], out


def test_logs_lists_duration_distance_altitude_and_modes(run: Run) -> None:
    d = describe(run.folder)
    assert 19.0 < d["duration_s"] <= 20.0
    assert d["distance_m"] > 5.0
    assert 5.0 < d["max_alt_m"] < 30.0
    assert d["mode_s"].get("GUIDED", 0.0) > 10.0
    assert not any("did not end cleanly" in p for p in d["problems"])


def test_the_recording_holds_config_version_camera_and_both_video_forms(run: Run) -> None:
    rec = Recording(run.folder)
    assert rec.meta["chasecam_version"] and rec.meta["source"] == "sim"
    assert rec.meta["scenario"] == "walk" and rec.meta["seed"] == 1
    assert (run.folder / "camera.yaml").is_file() and (run.folder / "scenario.yaml").is_file()
    assert rec.config_data["chase"] == dataclasses.asdict(recorded_config(rec).chase)
    assert (run.folder / "video-0000.mjpeg").read_bytes()[:2] == b"\xff\xd8"
    assert len(rec.frame_index()) == 600 and rec.has_exact_frames()
    summary = rec.summary()
    assert summary["dropped_records"] == 0 and summary["dropped_frames"] == 0


def test_replay_on_the_command_line_says_the_tracks_are_identical(
    run: Run, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(run.folder.parent), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "tracks: identical (600 track sets, bit for bit)" in out
    assert "(0 missing)" in out


def test_logs_on_the_command_line_lists_the_recording(
    run: Run, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["logs", str(run.folder.parent)]) == 0
    out = capsys.readouterr().out
    assert run.folder.name in out and "GUIDED" in out
