"""A camera fixed to the frame: its pose is the vehicle's attitude composed with the mount."""

import math

import numpy as np
from builders import flying

from chasecam.geometry import R_NB_from_euler, R_NC_from_gimbal
from chasecam.localisation import PoseBuffer
from chasecam.msgs import VehicleState


def _state(t, roll, pitch, yaw):
    v = flying(t)
    return VehicleState(
        **{
            **{f: getattr(v, f) for f in v.__slots__},
            "roll_rad": roll,
            "pitch_rad": pitch,
            "yaw_rad": yaw,
        }
    )


def test_a_fixed_camera_needs_no_gimbal_and_turns_with_the_body():
    pb = PoseBuffer(fixed_mount_rpy_rad=(0.0, math.radians(-35.0), 0.0))
    pb.add_vehicle(_state(1.0, 0.0, math.radians(-10.0), math.radians(90.0)))
    pose = pb.at(1.0)
    assert pose is not None
    assert abs(pose.pitch_rad - math.radians(-45.0)) < 1e-9  # nose-down 10° adds to the tilt
    assert abs(pose.yaw_rad - math.radians(90.0)) < 1e-9
    assert abs(pose.roll_rad) < 1e-9


def test_a_rolled_vehicle_gives_the_same_camera_rotation_as_composing_the_matrices():
    roll, pitch, yaw, mount = 0.2, -0.1, 1.0, -0.6
    pb = PoseBuffer(fixed_mount_rpy_rad=(0.0, mount, 0.0))
    pb.add_vehicle(_state(1.0, roll, pitch, yaw))
    p = pb.at(1.0)
    want = R_NB_from_euler(roll, pitch, yaw) @ R_NC_from_gimbal(0.0, mount, 0.0)
    got = R_NC_from_gimbal(p.yaw_rad, p.pitch_rad, p.roll_rad)
    assert np.allclose(got, want, atol=1e-12)


def test_a_gimballed_camera_still_waits_for_gimbal_reports():
    pb = PoseBuffer()
    pb.add_vehicle(_state(1.0, 0.0, 0.0, 0.0))
    assert pb.at(1.0) is None


def test_the_lever_arm_moves_the_camera_with_the_attitude():
    pb = PoseBuffer(fixed_mount_rpy_rad=(0.0, -0.5, 0.0), lever_arm_frd_m=np.array([0.2, 0, 0]))
    pb.add_vehicle(_state(1.0, 0.0, 0.0, math.pi / 2))
    p = pb.at(1.0)
    assert np.allclose(p.pos_ned_m - flying(1.0).pos_ned_m, [0.0, 0.2, 0.0], atol=1e-12)
