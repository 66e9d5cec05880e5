"""The Stanford Drone Dataset loader, on a small file in the same format written here."""

import math

import numpy as np
import pytest

from chasecam.schema import ConfigError
from chasecam.sim import sdd
from chasecam.sim.config import ActorConfig, RecordedTrackConfig, SddConfig, WorldConfig
from chasecam.sim.world import World

SCALE = 0.05  # m/px


def _write_dataset(root, jitter_px: float = 0.0):
    """Two tracks: a biker going right at 4 m/s for 10 s, a pedestrian going down at 1 m/s."""
    rng = np.random.default_rng(0)
    (root / "scene" / "video0").mkdir(parents=True)
    (root / "estimated_scales.yaml").write_text(
        f"scene:\n  video0:\n    certainty: 1.0\n    scale: {SCALE}\n"
    )
    lines = []
    for f in range(0, 301):
        x = 100 + (4.0 / SCALE) * f / 30 + rng.normal(0, jitter_px)
        y = 400 + rng.normal(0, jitter_px)
        lost = 1 if 100 <= f < 110 else 0
        lines.append(
            f'1 {x - 10:.0f} {y - 20:.0f} {x + 10:.0f} {y + 20:.0f} {f} {lost} 0 0 "Biker"'
        )
    for f in range(60, 241):
        y = 100 + (1.0 / SCALE) * (f - 60) / 30
        lines.append(f'2 490 {y - 15:.0f} 510 {y + 15:.0f} {f} 0 0 1 "Pedestrian"')
    (root / "scene" / "video0" / "annotations.txt").write_text("\n".join(lines) + "\n")


def test_tracks_are_read_with_labels_and_lost_samples_dropped(tmp_path):
    _write_dataset(tmp_path)
    v = sdd.load_video(tmp_path, "scene/video0")
    assert set(v.tracks) == {1, 2}
    assert v.label(1) == "Biker" and v.label(2) == "Pedestrian"
    assert len(v.tracks[1].frames) == 301 - 10
    assert v.longest("Biker") == 1 and v.scale_m_per_px == SCALE


def test_pixels_become_metres_at_the_videos_scale_and_the_sim_rate(tmp_path):
    _write_dataset(tmp_path)
    v = sdd.load_video(tmp_path, "scene/video0")
    path = v.path(1, sdd.Placement(), rate_hz=100.0, smooth_s=0.0, start_s=0.0)
    assert path.dt_s == pytest.approx(0.01)
    speed = np.hypot(*(path.ne_m[-1] - path.ne_m[0])) / path.duration_s
    assert speed == pytest.approx(4.0, abs=0.05)
    # Image x (right) is east with no rotation: the biker goes east.
    d = path.ne_m[-1] - path.ne_m[0]
    assert d[1] == pytest.approx(40.0, abs=0.5) and abs(d[0]) < 0.5


def test_smoothing_removes_most_of_the_annotation_jitter(tmp_path):
    _write_dataset(tmp_path, jitter_px=3.0)
    v = sdd.load_video(tmp_path, "scene/video0")
    raw = v.path(1, sdd.Placement(), 100.0, 0.0, 0.0)
    smooth = v.path(1, sdd.Placement(), 100.0, 0.5, 0.0)

    def speed_sd(p):
        s = np.hypot(*np.diff(p.ne_m[::10], axis=0).T) / (10 * p.dt_s)
        return float(np.std(s[20:-20]))

    assert speed_sd(smooth) < 0.25 * speed_sd(raw)


def test_a_placement_moves_and_rotates_the_scene(tmp_path):
    _write_dataset(tmp_path)
    v = sdd.load_video(tmp_path, "scene/video0")
    p = v.path(1, sdd.Placement(100.0, -50.0, 90.0), 100.0, 0.0, 0.0)
    d = p.ne_m[-1] - p.ne_m[0]
    # Rotating the video's "up" 90° clockwise turns its "east" into south.
    assert d[0] == pytest.approx(-40.0, abs=0.5) and abs(d[1]) < 0.5
    centre = 0.5 * (p.ne_m.min(axis=0) + p.ne_m.max(axis=0))
    assert np.all(np.abs(centre - [100.0, -50.0]) < 25)


def test_a_world_actor_follows_the_recorded_track_and_the_crowd_comes_from_the_video(tmp_path):
    _write_dataset(tmp_path)
    cfg = WorldConfig(
        sdd=SddConfig(
            data_dir=str(tmp_path),
            crowd_video="scene/video0",
            crowd_labels=["Pedestrian"],
            crowd_lookalikes=1,
            smooth_s=0.2,
            loop=False,
        )
    )
    subj = ActorConfig(
        motion="recorded", track=RecordedTrackConfig(video="scene/video0", track_id=1), shirt="red"
    )
    w = World([subj], np.random.default_rng(0), cfg)
    assert [a.kind for a in w.actors] == ["biker", "pedestrian"]
    crowd = w.actors[1]
    assert crowd.cfg.shirt == "red" and not crowd.present  # starts 2 s into the video
    p0 = w.actors[0].pos_ne_m.copy()
    for _ in range(300):
        w.step(0.01)
    assert crowd.present
    assert np.hypot(*(w.actors[0].pos_ne_m - p0)) == pytest.approx(12.0, abs=0.6)
    assert math.hypot(*w.actors[0].vel_ne_m_s) == pytest.approx(4.0, abs=0.3)


def test_a_missing_dataset_is_a_clear_error_saying_where_to_point(tmp_path):
    with pytest.raises(sdd.SddDataMissing, match="--sdd-dir or world.sdd.data_dir"):
        sdd.load_video(tmp_path / "absent", "scene/video0")
    assert not sdd.available(tmp_path / "absent")


def test_a_malformed_row_names_the_file_and_line(tmp_path):
    _write_dataset(tmp_path)
    f = tmp_path / "scene" / "video0" / "annotations.txt"
    f.write_text(f.read_text() + '7 1 2 three 4 5 0 0 0 "Biker"\n')
    with pytest.raises(ConfigError, match=r"annotations.txt:\d+: not an SDD annotation row"):
        sdd.parse_annotations(f)


def test_the_real_dataset_when_present_has_bikers_at_plausible_speeds():
    if not sdd.available():
        pytest.skip(f"Stanford Drone Dataset not found at {sdd.resolve_data_dir(None)}")
    v = sdd.load_video(sdd.resolve_data_dir(None), "gates/video4")
    p = v.path(v.longest("Biker"), sdd.Placement(), 100.0, 0.5, 0.0)
    speed = np.hypot(*np.diff(p.ne_m, axis=0).T) / p.dt_s
    assert 2.0 < float(np.median(speed)) < 8.0
