"""``chasecam fly --record``: the live runner records what crossed its transport and camera."""

from __future__ import annotations

import socket
from pathlib import Path

import cv2
import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.companion.config import DeploymentConfig
from chasecam.companion.live import LiveRunner
from chasecam.companion.replay import replay
from chasecam.link.tlog import read_tlog
from chasecam.record import Recording, RecordOptions
from chasecam.schema import load


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def clip(tmp_path: Path) -> Path:
    path = tmp_path / "clip.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (320, 240))
    rng = np.random.default_rng(0)
    for _ in range(20):
        w.write(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    w.release()
    return path


def test_fly_records_the_transports_bytes_both_ways_and_the_camera(
    tmp_path: Path, clip: Path
) -> None:
    port = _free_port()
    cfg = load(
        DeploymentConfig,
        {
            "connection": {"url": f"udpin:127.0.0.1:{port}"},
            "camera": {"uri": str(clip), "width_px": 320, "height_px": 240},
        },
    )
    runner = LiveRunner(cfg)
    folder = runner.start_recording(tmp_path / "rec", RecordOptions(video="both"))
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = vehicle.heartbeat_encode(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 81, 4, 4
    ).pack(vehicle)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        runner.camera_node.start()
        for _ in range(300):  # ~0.6 s of the loop at its 2 ms poll
            s.sendto(hb, ("127.0.0.1", port))
            runner.step()
            if runner.frames >= 10:
                break
        runner._shutdown()
    rec = Recording(folder)
    assert rec.summary() is not None and rec.meta["source"] == "fly"
    kinds = [inp.kind for inp, _ in rec.inputs()]
    assert "rx" in kinds and kinds.count("frame") == runner.frames >= 10
    types = [(m.get_type(), m.get_srcComponent()) for _, m in read_tlog(rec.tlog)]
    assert ("HEARTBEAT", 1) in types  # from the vehicle
    assert ("HEARTBEAT", mavlink.MAV_COMP_ID_ONBOARD_COMPUTER) in types  # from chasecam
    out = replay(rec)
    assert out.frames == runner.frames and out.missing_frames == 0
