"""Look-alikes that overlap in a rendered frame are split into one detection each."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chasecam.geometry import R_NC_from_gimbal
from chasecam.msgs import Frame
from chasecam.perception.blobsplit import column_parts, notch_rows, shirt_width_px
from chasecam.perception.colour import ColourBlobDetector
from chasecam.sim.config import ActorConfig, CameraConfig
from chasecam.sim.render import Renderer, camera_from_config
from chasecam.sim.world import World

ALT_M, ELEV_DEG = 12.0, 35.0  # the crowd scenario's chase


def _render(actors: list[ActorConfig], from_deg: float = 180.0, seed: int = 0):
    """A 640 × 480 frame (noise σ 3) from the chase's vantage, aimed at the first actor."""
    cam = CameraConfig(width_px=640, height_px=480, hfov_deg=70.0, noise_sigma=3.0)
    world = World(actors, np.random.default_rng(seed), None)
    r = Renderer(camera_from_config(cam), np.random.default_rng(seed + 1), cam)
    target = world.present_actors()[0].centre_ned_m()
    back = ALT_M / math.tan(math.radians(ELEV_DEG))
    a = math.radians(from_deg)
    pos = target + np.array([back * math.cos(a), back * math.sin(a), -ALT_M])
    d = target - pos
    R_NC = R_NC_from_gimbal(math.atan2(d[1], d[0]), math.atan2(-d[2], math.hypot(d[0], d[1])))
    img, truths = r.render(pos, R_NC, world.present_actors(), world.trees)
    return img, truths


def _shirt_px(t) -> np.ndarray:
    """The shirt's centre in the image: 0.345 of the body's box below its top."""
    x, y, w, h = t.box_xywh_px
    return np.array([x + w / 2, y + 0.345 * h])


def _red(n_m: float, e_m: float, heading_deg: float = 0.0) -> ActorConfig:
    return ActorConfig(
        motion="static",
        start_n_m=n_m,
        start_e_m=e_m,
        heading_deg=heading_deg,
        shirt="red",
        trousers="blue",
    )


@pytest.mark.parametrize(
    ("second", "case"),
    [((1.0, 0.1), "one behind the other"), ((0.0, 0.55), "side by side")],
)
def test_two_overlapping_look_alikes_give_two_detections_at_their_shirts(second, case) -> None:
    # The camera looks north from the south: +n is further away, +e to the right.
    img, truths = _render([_red(0.0, 0.0), _red(*second, heading_deg=30.0)])
    assert all(t.visible_fraction > 0.3 for t in truths), case
    frame = Frame(0.0, img, 1)
    merged = ColourBlobDetector(split_merged=False).detect(frame).detections
    assert len(merged) == 1, f"{case}: the two shirts should touch in the image"
    dets = ColourBlobDetector().detect(frame).detections
    assert len(dets) == 2, case
    for t in truths:
        truth = _shirt_px(t)
        d = min(dets, key=lambda d: float(np.linalg.norm(d.centre_px - truth)))
        err = d.centre_px - truth
        assert np.linalg.norm(err) < 3.5, (case, t.actor_id, err)
        assert float(err @ np.linalg.solve(d.cov_px2, err)) < 9.0  # inside its 3σ ellipse
    # each detection claims a different person
    owners = {
        min(truths, key=lambda t: float(np.linalg.norm(_shirt_px(t) - d.centre_px))).actor_id
        for d in dets
    }
    assert len(owners) == 2


@pytest.mark.parametrize("heading_deg", [0.0, 45.0, 90.0, 150.0])
def test_one_person_seen_from_any_side_is_never_split(heading_deg) -> None:
    img, truths = _render([_red(0.0, 0.0, heading_deg)], seed=int(heading_deg))
    dets = ColourBlobDetector().detect(Frame(0.0, img, 1)).detections
    assert len(dets) == 1
    assert np.linalg.norm(dets[0].centre_px - _shirt_px(truths[0])) < 3.0


def test_the_notch_of_a_nearer_head_starts_a_new_part_but_a_top_notch_does_not() -> None:
    shirt = np.ones((18, 12), bool)
    shirt[:3, 4:8] = False  # the wearer's own head: a notch at the top only
    assert notch_rows(shirt) == []
    stack = np.ones((30, 12), bool)
    stack[:3, 4:8] = False
    stack[12:16, 4:8] = False  # the nearer person's head in front of the further shirt
    assert notch_rows(stack) == [12]


def test_two_shirts_side_by_side_are_cut_but_a_ragged_shape_is_not() -> None:
    pair = np.zeros((16, 22), bool)  # two shirts side by side, touching at the arms
    pair[:14, :10] = True
    pair[2:, 12:] = True
    pair[5:9, 10:12] = True
    parts = column_parts(pair, shirt_width_px(pair))
    assert len(parts) == 2 and sum(int(p.sum()) for p in parts) == int(pair.sum())
    ragged = np.zeros((14, 10), bool)  # an L of thin strokes (a shirt seen through leaves)
    ragged[:3, :] = True
    ragged[:, 8:] = True
    assert len(column_parts(ragged, shirt_width_px(ragged))) == 1
