"""Scenario files are validated with errors that name the key; runs are deterministic."""

import hashlib

import numpy as np
import pytest
import yaml

from chasecam.app.cli import main
from chasecam.app.cmd_render import closed_loop
from chasecam.app.scenario import LIBRARY, available, load_scenario
from chasecam.bus import Bus
from chasecam.schema import ConfigError
from chasecam.sim import sdd
from chasecam.sim.config import CameraConfig
from chasecam.sim.lockstep import Simulation
from chasecam.sim.truth_io import read_truth


def _write(tmp_path, patch: dict, base: str = "walk"):
    data = yaml.safe_load(available()[base].read_text())
    for path, value in patch.items():
        d = data
        keys = path.split(".")
        for k in keys[:-1]:
            d = d.setdefault(k, {}) if not k.isdigit() else d[int(k)]
        d[keys[-1] if not keys[-1].isdigit() else int(keys[-1])] = value
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def test_every_library_scenario_exists_and_loads():
    assert set(LIBRARY) <= set(available())
    for name in LIBRARY:
        assert load_scenario(name).name == name


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"world.terain": "flat"}, r"world.terain: unknown key"),
        ({"camera.k1": "strong"}, r"camera.k1: expected a number"),
        ({"camera.fps": 240}, r"camera.fps: 240.0 \(Hz\) is out of range \[15.0, 60.0\]"),
        ({"world.slope_deg": 50}, r"world.slope_deg: 50.0 \(deg\) is out of range"),
        ({"actors.0.motion": "skater"}, r"actors\[0\].motion: 'skater' is not one of"),
        ({"actors.0.shirt": "teal"}, r"actors\[0\].shirt: 'teal' is not one of"),
        ({"world.trees.count": 2.5}, r"world.trees.count: expected a whole number"),
        (
            {"vehicle.params.SIM_NOT_A_PARAM": 20},
            r"vehicle.params.SIM_NOT_A_PARAM: not a "
            r"parameter the simulated vehicle honours",
        ),
        ({"duration_s": 30}, r"duration_s: library scenario 'walk' must last 60–180 s"),
    ],
)
def test_a_bad_scenario_value_is_rejected_naming_the_key(tmp_path, patch, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario(_write(tmp_path, patch))


def test_the_cli_reports_a_bad_scenario_as_an_error_not_a_crash(tmp_path, capsys):
    rc = main(
        [
            "render",
            "--scenario",
            _write(tmp_path, {"camera.drop_pct": 95}),
            "--out",
            str(tmp_path / "x.mp4"),
            "--quiet",
        ]
    )
    assert rc == 2
    assert "camera.drop_pct: 95.0 (%) is out of range" in capsys.readouterr().err


def _frame_hashes(name: str, seed: int, seconds: float) -> list[str]:
    sc = load_scenario(name)
    _, frames = closed_loop(sc, seed, seconds)
    return [hashlib.sha256(f.image.tobytes()).hexdigest() for f, _ in frames]


def test_the_same_scenario_and_seed_give_byte_identical_frames():
    a = _frame_hashes("trees", 3, 3.0)
    b = _frame_hashes("trees", 3, 3.0)
    assert len(a) == 90 and a == b
    assert _frame_hashes("trees", 4, 0.5) != a[:15]


def test_dropped_frames_use_up_their_sequence_numbers():
    sc = load_scenario("lossy")
    sim, frames = closed_loop(sc, 1, 10.0)
    seqs = [f.seq for f, _ in frames]
    assert sim.frames_dropped == sim.frame_seq - len(seqs)
    share = sim.frames_dropped / sim.frame_seq
    assert 0.12 < share < 0.28
    gaps = np.diff(seqs)
    assert gaps.max() >= 2 and gaps.min() == 1


def test_frame_timing_jitters_about_the_nominal_rate():
    sc = load_scenario("lossy")
    sim = Simulation(
        sc.home, sc.actors, CameraConfig(jitter_ms=8.0), sc.vehicle, 1, Bus(), world=sc.world
    )
    times = []
    while sim.t_s < 10.0:
        if sim.step():
            times.append(sim.t_s)
    dt = np.diff(times)
    assert abs(np.mean(dt) - 1 / 30) < 0.002
    assert dt.std() > 0.004


def test_the_camera_sits_at_its_mount_offset_from_the_vehicle():
    sc = load_scenario("walk")
    sim = Simulation(
        sc.home, sc.actors, CameraConfig(mount_x_m=0.2, mount_z_m=0.1), sc.vehicle, 1, Bus()
    )
    sim.vehicle.body.state.yaw_rad = np.pi / 2  # facing east: forward is +east
    pos, _ = sim.camera_pose()
    v = sim.vehicle.body.state.pos_ned_m
    assert np.allclose(pos - v, [0.0, 0.2, 0.1], atol=1e-9)


def test_render_writes_a_video_and_a_truth_line_for_every_frame(tmp_path):
    out = tmp_path / "walk.mp4"
    assert (
        main(
            [
                "render",
                "--scenario",
                "walk",
                "--out",
                str(out),
                "--duration",
                "2",
                "--truth",
                "--quiet",
            ]
        )
        == 0
    )
    import cv2

    cap = cv2.VideoCapture(str(out))
    n = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        n += 1
        assert img.shape == (480, 640, 3)
    frames = read_truth(tmp_path / "walk.truth.jsonl")
    assert n == len(frames) == 60
    assert all(sum(a.is_subject for a in f.actors) == 1 for f in frames)


def test_render_can_write_one_still(tmp_path):
    out = tmp_path / "s.png"
    assert (
        main(["render", "--scenario", "crowd", "--out", str(out), "--still", "1.0", "--quiet"]) == 0
    )
    import cv2

    assert cv2.imread(str(out)).shape == (480, 640, 3)
    (f,) = read_truth(tmp_path / "s.truth.jsonl")
    assert f.stamp_s >= 1.0 and len(f.actors) == 4


def test_sdd_scenarios_without_the_data_fail_with_a_clear_message(tmp_path, capsys):
    rc = main(
        [
            "render",
            "--scenario",
            "sdd-gates",
            "--out",
            str(tmp_path / "g.mp4"),
            "--sdd-dir",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert rc == 2
    assert "Stanford Drone Dataset not found" in capsys.readouterr().err
    assert sdd.available(tmp_path) is False
