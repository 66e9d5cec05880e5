"""The world process: a vehicle over MAVLink, its camera served as MJPEG, its truth scored.

Real processes and sockets on loopback: ``chasecam sitl`` (which starts the world with
``--scenario``), ``chasecam world`` against a vehicle started separately, and a fake
vehicle sending hostile telemetry. Every read has a deadline; every process is killed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import socket
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from sitl_harness import CHASECAM, ROOT, free_tcp_port, free_udp_port, start_sitl

from chasecam.bench import Metrics
from chasecam.perception.grabber import Grabber
from chasecam.perception.sources import CameraError, MjpegHttpSource


def _open_camera(url: str, timeout_s: float = 20.0) -> MjpegHttpSource:
    """An opened source on ``url``, retried until the server is up."""
    end = time.monotonic() + timeout_s
    while True:
        src = MjpegHttpSource(url, timeout_s=1.0)
        try:
            src.open()
            return src
        except CameraError:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


class _Opened:
    """A source already opened: the grabber's open() leaves it be."""

    def __init__(self, src: MjpegHttpSource) -> None:
        self.src = src
        self.uri, self.is_live = src.uri, True

    def open(self) -> None:
        pass

    def read(self):  # noqa: ANN201
        return self.src.read()

    def close(self) -> None:
        self.src.close()


def _next_frame(g: Grabber, timeout_s: float = 5.0, pump=None):  # noqa: ANN001, ANN202
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        f = g.get(0.0 if pump else 0.2)
        if f is not None:
            return f
        if pump is not None:
            pump()
    raise AssertionError(f"no camera frame within {timeout_s} s (error: {g.error})")


def _sky_share(img: np.ndarray) -> float:
    """Share of the top fifth of the image that is sky (light: blue channel > 180)."""
    top = img[: img.shape[0] // 5]
    return float(np.mean(top[..., 0] > 180))


def _port_closed(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
        return False
    except OSError:
        return True


def test_sitl_with_a_scenario_serves_a_live_camera_whose_view_changes_as_it_flies(tmp_path):
    port = free_tcp_port()
    gen = start_sitl(
        tmp_path, extra=["--scenario", "walk", "--camera", f"127.0.0.1:{port}"], speedup=1.0
    )
    s = next(gen)

    def pump() -> None:  # the world's streams reach every endpoint: keep our sockets drained
        s.gcs.recv(0.01)
        s.comp.recv(0.0)

    try:
        g = Grabber(_Opened(_open_camera(f"http://127.0.0.1:{port}/camera.mjpg")))
        g.start()
        frames = [_next_frame(g, pump=pump) for _ in range(10)]
        stamps = [f.stamp_s for f in frames]
        assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
        assert abs(time.monotonic() - stamps[-1]) < 0.2
        on_ground = _sky_share(frames[-1].image)
        assert on_ground > 0.9  # gimbal level on the ground: the top of the view is sky
        # fly: take off and tilt the gimbal 60° down
        s.gcs.takeoff(5.0)
        assert s.gcs.command(1000, -60, 0, math.nan, math.nan, 0) == 0
        end = time.monotonic() + 10.0
        flying = on_ground
        while flying > 0.1 and time.monotonic() < end:
            f = _next_frame(g, pump=pump)
            assert abs(time.monotonic() - f.stamp_s) < 0.2
            flying = _sky_share(f.image)
        assert flying <= 0.1  # looking down from 5 m: grass everywhere
        g.stop()
    finally:
        gen.close()  # kills chasecam sitl (SIGKILL): the world must go too
    end = time.monotonic() + 10.0
    while not _port_closed(port) and time.monotonic() < end:
        time.sleep(0.1)
    assert _port_closed(port)


@pytest.fixture
def world_proc(tmp_path: Path) -> Iterator[tuple[subprocess.Popen, int, int, Path]]:
    """A ``chasecam world`` listening on UDP for a vehicle, with a truth file."""
    udp, http = free_udp_port(), free_tcp_port()
    truth = tmp_path / "run.truth.jsonl"
    proc = subprocess.Popen(
        [
            *CHASECAM,
            "world",
            "--vehicle",
            f"udpin:127.0.0.1:{udp}",
            "--scenario",
            "walk",
            "--http",
            f"127.0.0.1:{http}",
            "--truth",
            str(truth),
        ],
        cwd=ROOT,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield proc, udp, http, truth
    finally:
        proc.kill()
        proc.wait(timeout=10)
        for f in (proc.stdout, proc.stderr):
            if f is not None:
                f.close()


def _lines(path: Path, kind: str) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue
        if d.get("type") == kind:
            out.append(d)
    return out


def _near(pos: list[float] | None, want: list[float], tol: float = 0.05) -> bool:
    return pos is not None and all(abs(a - b) <= tol for a, b in zip(pos, want, strict=True))


def _wait_lines(
    path: Path, kind: str, n: int, timeout_s: float, pump: Callable[[], None] | None = None
) -> list[dict]:
    """The file's ``kind`` lines once there are ``n``; ``pump`` keeps clients read meanwhile."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        got = _lines(path, kind)
        if len(got) >= n:
            return got
        if pump is None:
            time.sleep(0.2)
        else:
            pump()
    raise AssertionError(f"fewer than {n} {kind!r} lines in {path} within {timeout_s} s")


def test_world_against_a_separate_vehicle_writes_truth_that_chasecam_score_scores(
    tmp_path, world_proc
):
    proc, udp, http, truth = world_proc
    gen = start_sitl(
        tmp_path,
        extra=["--scenario", "walk", "--no-world", "--out", f"udpout:127.0.0.1:{udp}"],
        speedup=5.0,
    )
    s = next(gen)

    def pump() -> None:  # the world's streams reach every endpoint: keep our sockets drained
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            s.gcs.recv(0.01)
            s.comp.recv(0.0)

    try:
        _wait_lines(truth, "origin", 1, 20.0, pump)
        s.gcs.takeoff(8.0)
        # a guided target: reported back by the vehicle, recorded as a setpoint received
        s.gcs.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 3576, 5.0, 3.0, -8.0, 0, 0, 0, 0, 0, 0, 0, 0
        )
        end = time.monotonic() + 10.0
        sp = []
        while time.monotonic() < end and not sp:
            sp = [d for d in _lines(truth, "setpoint") if _near(d["pos_ned_m"], [5.0, 3.0, -8.0])]
            pump()
        frames = _wait_lines(truth, "frame", 60, 20.0, pump)
        worlds = _wait_lines(truth, "world", 20, 20.0, pump)
    finally:
        gen.close()
    proc.terminate()
    proc.wait(timeout=10)
    assert proc.returncode == 0
    origin = _lines(truth, "origin")[0]
    assert origin["source"] == "home"
    assert (origin["lat_deg"], origin["lon_deg"]) == pytest.approx((-31.9804, 115.8175))
    assert sp, "the guided target the vehicle reported is not in the truth file"
    assert sp[0]["msg_type"] == "POSITION_TARGET_GLOBAL_INT" and sp[0]["finite"] is True
    seqs = [f["frame"] for f in frames]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    # served after its capture (rendered and encoded between), well within a frame period
    lag = [f["published_unix_s"] - f["capture_unix_s"] for f in frames]
    assert 0.0 < min(lag) and max(lag) < 1.0
    assert min(w["vehicle_pos_ned_m"][2] for w in _lines(truth, "world")) < -7.0  # flew up
    assert worlds[0]["actors"][0]["is_subject"] is True
    out = tmp_path / "m.json"
    score = subprocess.run(
        [*CHASECAM, "score", str(truth), "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert score.returncode == 0, score.stderr
    m = json.loads(out.read_text())
    assert list(m) == [f.name for f in dataclasses.fields(Metrics)]  # as chasecam sim --json
    assert m["scenario"] == "walk" and m["frames"] >= 60 and m["setpoints_sent"] >= 1
    assert m["fence_violations"] == 0 and m["nonfinite_setpoints"] == 0
    assert math.isnan(m["geolocation_rmse_m"])  # the companion's estimate is not in the file
    assert "in_frame_pct" in score.stdout


class _FakeVehicle:
    """A vehicle of our own making: valid-CRC MAVLink over UDP, any field values we like."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addr = ("127.0.0.1", port)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)

    def send(self, msg: mavlink.MAVLink_message) -> None:
        self.sock.sendto(msg.pack(self.mav), self.addr)

    def good(self, t_ms: int, yaw: float = 0.5) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(2, 3, 81, 4, 4, 3))
        self.send(mavlink.MAVLink_attitude_message(t_ms, 0.0, 0.0, yaw, 0, 0, 0))
        lat, lon = int(-31.9804 * 1e7), int(115.8175 * 1e7)
        self.send(
            mavlink.MAVLink_global_position_int_message(t_ms, lat, lon, 30000, 10000, 0, 0, 0, 0)
        )
        self.send(
            mavlink.MAVLink_home_position_message(
                lat, lon, 20000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0
            )
        )


def test_the_world_survives_hostile_telemetry_and_keeps_serving_an_unmoved_camera(world_proc):
    proc, udp, http, truth = world_proc
    fake = _FakeVehicle(udp)
    t_ms = 1000
    end = time.monotonic() + 20.0
    while not _lines(truth, "world") and time.monotonic() < end:
        fake.good(t_ms)
        t_ms += 50
        time.sleep(0.05)
    before = _wait_lines(truth, "world", 1, 5.0)[-1]
    assert before["vehicle_pos_ned_m"] == pytest.approx([0.0, 0.0, -10.0], abs=0.01)
    nan = math.nan
    lat, lon = int(-31.9804 * 1e7), int(115.8175 * 1e7)
    # degE7 fields are int32: 214.7° is as far as "lat 900°" goes on the wire (SIM_STATE's
    # float lat carries 900 itself)
    hostile = [
        mavlink.MAVLink_attitude_message(t_ms + 50, nan, nan, nan, nan, nan, nan),
        mavlink.MAVLink_attitude_message(t_ms + 60, 0.0, math.inf, 1e30, 0, 0, 0),
        mavlink.MAVLink_global_position_int_message(
            t_ms + 70, 2**31 - 1, lon, 30000, 0, 0, 0, 0, 0
        ),
        mavlink.MAVLink_global_position_int_message(t_ms + 80, lat, lon, -(2**31), 0, 0, 0, 0, 0),
        mavlink.MAVLink_attitude_message(5, 1.0, 0.5, -2.0, 0, 0, 0),  # time going backwards
        mavlink.MAVLink_global_position_int_message(6, lat + 10**6, lon, 90000, 0, 0, 0, 0, 0),
        mavlink.MAVLink_simstate_message(nan, nan, nan, 0, 0, 0, 0, 0, 0, 2**31 - 1, lon),
        mavlink.MAVLink_sim_state_message(*[nan] * 13, 900.0, 0.0, nan, 0, 0, nan, 0, 0, 0, 0),
        mavlink.MAVLink_gimbal_device_attitude_status_message(
            0, 0, t_ms + 90, 44, [nan, 0, 0, 0], 0, 0, 0, 0, 0, 0, 0
        ),
        mavlink.MAVLink_home_position_message(2**31 - 1, lon, 0, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0),
    ]
    for _ in range(5):
        for m in hostile:
            fake.send(m)
        time.sleep(0.05)
    n_frames = len(_lines(truth, "frame"))
    _wait_lines(truth, "frame", n_frames + 30, 10.0)  # still rendering
    assert proc.poll() is None
    after = _lines(truth, "world")[-1]
    assert after["vehicle_pos_ned_m"] == pytest.approx(before["vehicle_pos_ned_m"], abs=0.01)
    assert after["vehicle_yaw_rad"] == pytest.approx(0.5, abs=1e-6)
    assert after["gimbal_pitch_rad"] == pytest.approx(before["gimbal_pitch_rad"], abs=1e-6)
    # and the camera is still served
    src = _open_camera(f"http://127.0.0.1:{http}/camera.mjpg", 5.0)
    try:
        got = None
        end = time.monotonic() + 5.0
        while got is None and time.monotonic() < end:
            got = src.read()
        assert got is not None and got[0].shape == (480, 640, 3)
    finally:
        src.close()
