"""Fixed mount (MNT1_TYPE 0): the camera is rigid on the airframe at its boresight pitch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.app.scenario import load_scenario
from chasecam.bus import Bus
from chasecam.geometry import R_BC, R_NB_from_euler, rot_y
from chasecam.sim.camera_mount import optical_axis_pitch_rad
from chasecam.sim.lockstep import Simulation
from chasecam.sim.vehicle import Home, SimVehicle


def _sim(mnt1_type: float, mount_pitch_deg: float = -35.0) -> Simulation:
    sc = load_scenario("walk")
    params = {**sc.vehicle.params, "MNT1_TYPE": mnt1_type}
    return Simulation(
        sc.home,
        sc.actors,
        dataclasses.replace(sc.camera, mount_pitch_deg=mount_pitch_deg),
        dataclasses.replace(sc.vehicle, params=params),
        1,
        Bus(),
        world=sc.world,
    )


def _set_attitude(sim: Simulation, roll: float, pitch: float, yaw: float) -> None:
    s = sim.vehicle.body.state
    s.roll_rad, s.pitch_rad, s.yaw_rad = roll, pitch, yaw


def test_with_no_mount_the_lockstep_camera_turns_with_the_body_attitude():
    sim = _sim(0.0, -35.0)
    for roll, pitch, yaw in [(0.0, 0.0, 0.0), (0.1, -0.2, 1.0), (-0.3, 0.25, -2.5)]:
        _set_attitude(sim, roll, pitch, yaw)
        _, R_NC = sim.camera_pose()
        want = R_NB_from_euler(roll, pitch, yaw) @ rot_y(math.radians(-35.0)) @ R_BC
        np.testing.assert_allclose(R_NC, want, atol=1e-12)
    # nose 10° down tilts the optical axis 10° further down; a gimbal would not
    _set_attitude(sim, 0.0, 0.0, 0.3)
    level = optical_axis_pitch_rad(sim.camera_pose()[1])
    _set_attitude(sim, 0.0, math.radians(-10.0), 0.3)
    tilted = optical_axis_pitch_rad(sim.camera_pose()[1])
    assert math.degrees(level) == pytest.approx(-35.0, abs=1e-6)
    assert math.degrees(tilted) == pytest.approx(-45.0, abs=1e-6)
    assert math.degrees(sim.truth().gimbal_pitch_rad) == pytest.approx(-45.0, abs=1e-6)


def test_with_a_gimbal_the_lockstep_camera_ignores_the_body_pitch():
    sim = _sim(1.0)
    sim.vehicle.gimbal.pitch_rad = math.radians(-30.0)
    _set_attitude(sim, 0.0, 0.0, 0.3)
    a = sim.camera_pose()[1]
    _set_attitude(sim, 0.2, math.radians(-10.0), 0.3)
    b = sim.camera_pose()[1]
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert math.degrees(optical_axis_pitch_rad(a)) == pytest.approx(-30.0, abs=1e-6)


def test_with_no_mount_the_vehicle_sends_no_gimbal_status_and_fails_gimbal_commands():
    v = SimVehicle(Home(-35.0, 149.0, 584.0), np.random.default_rng(0), {"MNT1_TYPE": 0})
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mavlink.MAVLink(None)
    sent = b"".join(
        gcs.command_long_encode(1, 1, cmd, 0, *p).pack(gcs)
        for cmd, p in [
            (511, (285, 20000, 0, 0, 0, 0, 0)),  # GIMBAL_DEVICE_ATTITUDE_STATUS at 50 Hz
            (1000, (-30, 0, math.nan, math.nan, 0, 0, 0)),
            (205, (-30, 0, 0, 0, 0, 0, 2)),
        ]
    )
    v.receive(sent)
    for _ in range(100):
        v.step(0.01)
    msgs = parser.parse_buffer(v.drain()) or []
    acks = {m.command: m.result for m in msgs if m.get_type() == "COMMAND_ACK"}
    assert acks == {511: 0, 1000: 4, 205: 4}  # ACCEPTED, FAILED, FAILED
    assert not [
        m for m in msgs if m.get_type() in ("GIMBAL_DEVICE_ATTITUDE_STATUS", "MOUNT_STATUS")
    ]
    assert v.gimbal.target_pitch_rad == 0.0


def test_the_fixed_mount_scenario_runs_in_lockstep():
    from chasecam.app.run_sim import run

    metrics, _, sim = run(load_scenario("fixed-mount"), 1, duration_s=3.0)
    assert not sim.vehicle.has_mount
    assert metrics.frames == 90
