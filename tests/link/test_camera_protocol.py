"""A ground station (pymavlink, sysid 255) finds chasecam's camera component, drags a box
around a look-alike (MAV_CMD_CAMERA_TRACK_RECTANGLE), sees it selected and
CAMERA_TRACKING_IMAGE_STATUS reported, then stops tracking. Lockstep, simulated clock."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import load_scenario
from chasecam.companion.operator import Operator

CAM = mavlink.MAV_COMP_ID_CAMERA


class Gcs:
    """The ground station's end: encodes commands, decodes what the companion sent."""

    def __init__(self) -> None:
        self.out: list[bytes] = []
        self.mav = mavlink.MAVLink(self, srcSystem=255, srcComponent=190)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.seen: list[mavlink.MAVLink_message] = []

    def write(self, b: bytes) -> None:
        self.out.append(bytes(b))

    def command(self, cmd: int, *params: float, target_component: int = CAM) -> bytes:
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(1, target_component, cmd, 0, *p)
        data = b"".join(self.out)
        self.out.clear()
        return data

    def parse(self, data: bytes) -> None:
        self.seen += [m for m in self.rx.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]

    def of(self, kind: str, comp: int | None = CAM) -> list[mavlink.MAVLink_message]:
        return [
            m
            for m in self.seen
            if m.get_type() == kind and (comp is None or m.get_srcComponent() == comp)
        ]


@pytest.fixture(scope="module")
def chase() -> tuple[ClosedLoop, Operator, Gcs]:
    loop = ClosedLoop(load_scenario("crowd"), 1)
    op = Operator(loop.companion, loop.sim.camera)
    op.attach_camera("http://127.0.0.1:8080/video.mjpg")
    gcs = Gcs()
    link = loop.companion.link
    drain = link.drain_packets

    def tapped() -> list[bytes]:  # what goes to the vehicle is what the GCS hears too
        packets = drain()
        gcs.parse(b"".join(packets))
        return packets

    link.drain_packets = tapped  # type: ignore[method-assign]
    while loop.sim.t_s < 30.0:
        loop.step()
    return loop, op, gcs


def step(loop: ClosedLoop, seconds: float) -> None:
    t_end = loop.sim.t_s + seconds
    while loop.sim.t_s < t_end:
        loop.step()


def test_the_camera_component_heartbeats_and_describes_itself_when_asked(chase) -> None:
    loop, op, gcs = chase
    hb = gcs.of("HEARTBEAT")
    assert hb and hb[-1].type == mavlink.MAV_TYPE_CAMERA
    link = loop.companion.link
    link.receive(
        gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_CAMERA_INFORMATION)
    )
    link.receive(
        gcs.command(
            mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 1
        )
    )
    step(loop, 0.1)
    info = gcs.of("CAMERA_INFORMATION")[-1]
    assert info.flags & mavlink.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
    assert (info.resolution_h, info.resolution_v) == (640, 480)
    vs = gcs.of("VIDEO_STREAM_INFORMATION")[-1]
    assert vs.uri == "http://127.0.0.1:8080/video.mjpg"
    acks = gcs.of("COMMAND_ACK")
    assert [a.result for a in acks[-2:]] == [0, 0]
    assert all(a.target_system == 255 for a in acks)


def test_a_rectangle_around_a_look_alike_selects_it_and_status_is_reported_then_stopped(
    chase,
) -> None:
    loop, op, gcs = chase
    link = loop.companion.link
    subject = loop.companion.supervisor.subject
    assert subject is not None
    others = [it for it in op.image_tracks if not it.is_subject and it.status == "confirmed"]
    assert others, "a look-alike in view"
    target = others[0]
    W, H = 640, 480
    u, v = target.uv_px
    box = ((u - 15) / W, (v - 25) / H, (u + 15) / W, (v + 25) / H)
    link.receive(gcs.command(mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE, *box))
    step(loop, 1.0)
    ack = [a for a in gcs.of("COMMAND_ACK") if a.command == mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE]
    assert ack[-1].result == mavlink.MAV_RESULT_ACCEPTED
    assert loop.companion.supervisor.subject.track_id == target.track_id
    status = gcs.of("CAMERA_TRACKING_IMAGE_STATUS")
    assert len(status) >= 4  # 5 Hz
    last = status[-1]
    assert last.tracking_status == mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
    assert last.tracking_mode == mavlink.CAMERA_TRACKING_MODE_RECTANGLE
    assert 0.0 <= last.rec_top_x < last.rec_bottom_x <= 1.0
    geo = gcs.of("CAMERA_TRACKING_GEO_STATUS")
    assert geo and geo[-1].lat != 0 and np.isfinite(geo[-1].h_acc)
    link.receive(gcs.command(mavlink.MAV_CMD_CAMERA_STOP_TRACKING))
    n = len(gcs.of("CAMERA_TRACKING_IMAGE_STATUS"))
    step(loop, 1.0)
    stop = [a for a in gcs.of("COMMAND_ACK") if a.command == mavlink.MAV_CMD_CAMERA_STOP_TRACKING]
    assert stop[-1].result == mavlink.MAV_RESULT_ACCEPTED
    assert len(gcs.of("CAMERA_TRACKING_IMAGE_STATUS")) == n  # quiet once stopped


def test_bad_tracking_commands_are_denied_and_nothing_changes(chase) -> None:
    loop, op, gcs = chase
    link = loop.companion.link
    before = loop.companion.supervisor.subject.track_id
    link.receive(gcs.command(mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE, 0.6, 0.6, 0.4, 0.4))
    link.receive(gcs.command(mavlink.MAV_CMD_CAMERA_TRACK_POINT, float("nan"), 2.0, 0.1))
    step(loop, 0.2)
    acks = gcs.of("COMMAND_ACK")[-2:]
    assert [a.result for a in acks] == [mavlink.MAV_RESULT_DENIED] * 2
    assert loop.companion.supervisor.subject.track_id == before
