"""``chasecam fly`` against the simulator as separate processes, over loopback UDP, in real
time: the vehicle and its world camera (``chasecam sitl --scenario``), the companion, and
the scorer reading the world's truth file. Nothing here is lockstep; every wait has a
deadline and every process is stopped.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

import pytest
from fly_harness import CHASECAM, ROOT, UdpRelay, free_tcp_port, free_udp_port, spawn, stop
from sitl_harness import _connect

pytestmark = pytest.mark.slow

GUIDED, LOITER = 4, 5


class Rig:
    """sitl (+ world) → relay → fly, and a ground station on its own sitl endpoint."""

    def __init__(self, tmp: Path, scenario: str = "walk", mavproxy: bool = False) -> None:
        self.tmp = tmp
        self.scenario = scenario
        self.procs: list[subprocess.Popen[bytes]] = []
        self.fly_port = free_udp_port()
        self.gcs_port = free_udp_port()
        self.cam_port = free_tcp_port()
        self.truth = tmp / "run.truth.jsonl"
        self.relay = UdpRelay(self.fly_port)
        vehicle_out = self.relay.vehicle_port
        if mavproxy:  # MAVProxy routes between the vehicle and the companion, as on drones
            vehicle_out = free_udp_port()
            self.procs.append(
                subprocess.Popen(
                    [
                        str(Path(CHASECAM[0]).parent / "mavproxy.py"),
                        f"--master=udpin:127.0.0.1:{vehicle_out}",
                        f"--out=udpout:127.0.0.1:{self.relay.vehicle_port}",
                        "--daemon",
                        "--non-interactive",
                        "--source-system=254",
                    ],
                    stdout=open(tmp / "mavproxy.log", "wb"),  # noqa: SIM115
                    stderr=subprocess.STDOUT,
                    cwd=tmp,
                )
            )
        self.sitl = spawn(
            [
                "sitl",
                "--scenario",
                scenario,
                "--speedup",
                "1",
                "--seed",
                "1",
                "--out",
                f"udpout:127.0.0.1:{vehicle_out}",
                "--out",
                f"udpout:127.0.0.1:{self.gcs_port}",
                "--camera",
                f"127.0.0.1:{self.cam_port}",
                "--truth",
                str(self.truth),
            ],
            tmp / "sitl.log",
        )
        self.procs.append(self.sitl)
        self.fly: subprocess.Popen[bytes] | None = None
        self._gcs = None

    @property
    def gcs(self):  # noqa: ANN201
        """A pymavlink ground station (sysid 255) on the vehicle's second endpoint."""
        if self._gcs is None:
            self._gcs = _connect(self.gcs_port, 255, 190, 6, 8)
        return self._gcs

    def start_fly(self, *extra: str, name: str = "fly") -> subprocess.Popen[bytes]:
        self.fly = spawn(
            [
                "fly",
                "--scenario",
                self.scenario,
                "--connect",
                f"udpin:127.0.0.1:{self.fly_port}",
                "--camera",
                f"http://127.0.0.1:{self.cam_port}/camera.mjpg",
                *extra,
            ],
            self.tmp / f"{name}.log",
        )
        self.procs.append(self.fly)
        return self.fly

    def setpoints(self, since: float = 0.0, until: float = math.inf) -> list[object]:
        return self.relay.sent("SET_POSITION_TARGET_GLOBAL_INT", since, until)

    def score(self) -> dict[str, object]:
        out = self.tmp / "metrics.json"
        r = subprocess.run(
            [
                *CHASECAM,
                "score",
                str(self.truth),
                "--scenario",
                self.scenario,
                "--json",
                str(out),
                "--quiet",
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 0, r.stderr
        return json.loads(out.read_text())

    def log(self, name: str = "fly") -> str:
        return (self.tmp / f"{name}.log").read_text(errors="replace")

    def close(self) -> None:
        for p in reversed(self.procs):
            stop(p)
        self.relay.close()
        if self._gcs is not None:
            self._gcs.conn.close()


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


def _commands(relay: UdpRelay, since: float = 0.0) -> list[int]:
    return [
        int(m.command)
        for kind in ("COMMAND_LONG", "COMMAND_INT")
        for m in relay.sent(kind, since)
        if int(m.command) in (400, 22, 176, 20, 21)  # arm, take-off, set mode, RTL, land
    ]


def _fly_and_score(r: Rig, seconds: float = 72.0) -> dict[str, object]:
    r.start_fly("--set", "consent.takeoff=true", "--duration", str(seconds))
    assert r.fly is not None
    r.fly.wait(seconds + 30)
    assert r.fly.returncode == 0, r.log()[-2000:]
    stop(r.sitl)
    return r.score()


def test_fly_follows_the_walker_over_udp_in_real_time_and_frames_it(rig):
    m = _fly_and_score(rig)
    assert m["frames"] >= 1000, m
    assert m["in_frame_pct"] >= 99.0, m
    assert m["fence_violations"] == 0 and m["nonfinite_setpoints"] == 0, m
    log = rig.log()
    assert "following track" in log and "Traceback" not in log


def test_the_same_with_mavproxy_routing_between_vehicle_and_companion(tmp_path):
    r = Rig(tmp_path, mavproxy=True)
    try:
        m = _fly_and_score(r)
    finally:
        r.close()
    assert m["in_frame_pct"] >= 99.0, m
    assert m["fence_violations"] == 0 and m["nonfinite_setpoints"] == 0, m


def test_the_pilot_takes_off_and_engages_with_guided_loiter_yields_guided_re_engages(rig):
    gcs = rig.gcs
    gcs.wait("HEARTBEAT", timeout=20)
    rig.start_fly()  # no consent keys: it must never arm, take off or change mode
    gcs.takeoff(12.0)  # the pilot's part: GUIDED, arm, NAV_TAKEOFF as a ground station does
    t_engaged = time.monotonic()
    assert _wait_setpoints(rig, t_engaged, 10.0), rig.log()[-2000:]
    time.sleep(15.0)  # following
    assert "following track" in rig.log()
    assert gcs.set_mode(LOITER) == 0
    t_loiter = time.monotonic()
    time.sleep(4.0)
    # The mode is known from the vehicle's HEARTBEAT (1 Hz, as ArduPilot's): chasecam stops
    # at the next one; guided targets in between are ignored by the vehicle outside GUIDED.
    late = rig.setpoints(t_loiter + 1.5)
    assert not late, f"{len(late)} setpoints later than a heartbeat after LOITER"
    assert gcs.set_mode(GUIDED) == 0
    t_back = time.monotonic()
    assert _wait_setpoints(rig, t_back, 5.0), rig.log()[-2000:]
    assert "re-engaged" in rig.log()
    assert _commands(rig.relay) == []  # nothing of the pilot's was ever sent by chasecam
    texts = [m.text for m in rig.relay.sent("STATUSTEXT")]
    assert any(t.startswith("chasecam: following track") for t in texts), texts


def _wait_setpoints(r: Rig, since: float, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if r.setpoints(since):
            return True
        time.sleep(0.1)
    return False


def test_a_five_second_link_cut_and_a_killed_companion_are_both_survived(rig, record_property):
    fly1 = rig.start_fly("--set", "consent.takeoff=true", name="fly1")
    gcs = rig.gcs
    gcs.wait("HEARTBEAT", timeout=20)
    assert gcs.interval(33, 4) == 0  # the ground station watches the vehicle's speed
    end = time.monotonic() + 60
    while time.monotonic() < end and "following track" not in rig.log("fly1"):
        time.sleep(0.5)
    assert "following track" in rig.log("fly1"), rig.log("fly1")[-2000:]
    time.sleep(5.0)
    # The radio goes out of range for 5 s.
    rig.relay.cut = True
    t_cut = time.monotonic()
    time.sleep(5.0)
    rig.relay.cut = False
    t_back = time.monotonic()
    silent = rig.setpoints(t_cut + 3.5, t_back)  # fly stopped once telemetry was 3 s old
    assert not silent, f"{len(silent)} setpoints sent into the cut link"
    gpi = _latest(gcs, "GLOBAL_POSITION_INT")
    assert math.hypot(gpi.vx, gpi.vy) < 100, "the vehicle did not hold by its guided timeout"
    assert _wait_setpoints(rig, t_back, 5.0)
    # Following again; the vehicle, held through the cut, catches the walker up. Killed
    # during that catch-up, the old companion's last target is still metres ahead of the
    # vehicle (4.3–6.6 m seen when killed 5 s after the resume), and the new companion
    # rightly starts where the vehicle is: killed mid-follow is killed once caught up.
    time.sleep(12.0)
    assert "resuming" in rig.log("fly1")
    # The companion dies without a word, and is started again.
    last = rig.setpoints()[-1]
    stop(fly1, sig=9)
    at_kill = _latest(gcs, "GLOBAL_POSITION_INT")
    lag = _dist_m(last.lat_int, last.lon_int, at_kill.lat, at_kill.lon)
    record_property("lag_at_kill_m", round(lag, 2))  # the vehicle to the last target
    t_restart = time.monotonic()
    rig.start_fly("--set", "consent.takeoff=true", name="fly2")
    drift = []  # the vehicle's distance from the last target until the new one's first
    end = time.monotonic() + 5.0
    while time.monotonic() < end and not rig.setpoints(t_restart):
        m = gcs.conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.1)
        if m is not None and m.get_srcComponent() == 1:
            drift.append(_dist_m(last.lat_int, last.lon_int, m.lat, m.lon))
    record_property("speed_at_kill_m_s", round(math.hypot(at_kill.vx, at_kill.vy) / 100, 2))
    record_property("drift_max_m", round(max(drift), 2) if drift else None)
    assert _wait_setpoints(rig, t_restart, 5.0), rig.log("fly2")[-2000:]
    first = rig.setpoints(t_restart)[0]
    gpi = _latest(gcs, "GLOBAL_POSITION_INT")
    # No jump: the new companion starts where the vehicle is (its first target holds it
    # there) and each target after it is within 5 m of the one before. The old one's last
    # target is where the vehicle was heading when it died; the vehicle flew on with that
    # target's velocity until its guided timeout (3 s) while the new one started (~3 s):
    # only feedforward_share (0.3) of the subject's speed is fed forward, the rest is a
    # position lead (planning/horizon.py), so that run-on is 0.3 × 1.5 m/s × 3 s (in
    # lockstep, the companion silenced at 30 s of walk seed 1: the vehicle 2.2 m behind
    # the last target, passing it and stopping 1.8 m beyond).
    jump = _dist_m(first.lat_int, first.lon_int, last.lat_int, last.lon_int)
    record_property("restart_jump_m", round(jump, 2))  # in --junitxml's report
    assert jump <= 5.0, f"the old companion's last target to the new one's first: {jump:.2f} m"
    assert _dist_m(first.lat_int, first.lon_int, gpi.lat, gpi.lon) <= 5.0
    time.sleep(3.0)
    after = rig.setpoints(t_restart)
    steps = [
        _dist_m(a.lat_int, a.lon_int, b.lat_int, b.lon_int)
        for a, b in zip(after, after[1:], strict=False)
    ]
    # The new companion's hold → its first vantage (9.1 m once, 19.9 m once before the
    # step bound) is flown at most join_speed_m_s beyond the target's own motion
    # (planning/join.py): every step, the first included, is 1–2 m at a walk.
    record_property("largest_step_m", round(max(steps), 2) if steps else None)
    assert steps and max(steps) <= 5.0, steps
    assert _commands(rig.relay, t_restart) == []  # no arming, no take-off again


def _latest(gcs, mtype: str):  # noqa: ANN001, ANN202
    """The newest ``mtype`` the ground station has received (its socket drained)."""
    last = None
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        m = gcs.conn.recv_match(blocking=False)
        if m is None:
            if last is not None:
                return last
            time.sleep(0.01)
            continue
        if m.get_type() == mtype and m.get_srcComponent() == 1:
            last = m
    assert last is not None, f"no {mtype}"
    return last


def _dist_m(lat1: int, lon1: int, lat2: int, lon2: int) -> float:
    """Horizontal distance (m) between two degE7 positions near the scenario's home."""
    return math.hypot(lat1 - lat2, (lon1 - lon2) * 0.848) * 0.01113


def test_a_fixed_camera_without_a_gimbal_follows_by_yawing(tmp_path):
    r = Rig(tmp_path, scenario="fixed-mount")
    try:
        m = _fly_and_score(r)
        log = r.log()
    finally:
        r.close()
    assert m["in_frame_pct"] >= 98.0, m
    assert m["fence_violations"] == 0, m
    assert "following track" in log
