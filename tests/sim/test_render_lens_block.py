"""The real-image region a block of the virtual image covers, taken from the lens's inverse
maps, holds every pixel the block's outline projects to."""

from __future__ import annotations

import numpy as np
import pytest

from chasecam.sim.config import CameraConfig
from chasecam.sim.render import Lens, camera_from_config


@pytest.mark.parametrize("k1, k2", [(-0.08, 0.01), (-0.25, 0.05), (0.1, 0.0)])
def test_a_blocks_region_holds_its_outline_through_the_lens(k1, k2):
    cam = camera_from_config(CameraConfig(k1=k1, k2=k2))
    lens = Lens(cam)
    vc = lens.virtual
    rng = np.random.default_rng(3)
    for _ in range(40):
        bw, bh = int(rng.integers(4, vc.width_px // 2)), int(rng.integers(4, vc.height_px // 2))
        ox = int(rng.integers(0, vc.width_px - bw + 1))
        oy = int(rng.integers(0, vc.height_px - bh + 1))
        x0, y0, x1, y1 = lens.block_region(bw, bh, ox, oy)
        # The block's outline (pixel edges), densely sampled, through the real lens.
        e = np.linspace(0.0, 1.0, 200)
        us = np.concatenate([e * bw, np.full(200, bw), e * bw, np.zeros(200)]) + ox - 0.5
        vs = np.concatenate([np.zeros(200), e * bh, np.full(200, bh), e * bh]) + oy - 0.5
        rays = np.stack([(us - vc.cx_px) / vc.fx_px, (vs - vc.cy_px) / vc.fy_px, np.ones(800)], 1)
        px, _ = cam.project(rays)
        px = np.clip(px, 0, [cam.width_px, cam.height_px])
        assert x0 <= np.floor(px[:, 0].min()) and y0 <= np.floor(px[:, 1].min())
        assert x1 >= np.ceil(px[:, 0].max()) and y1 >= np.ceil(px[:, 1].max())
        # … and not much more than it (the 2–3 px margin and one virtual px).
        assert x1 - x0 <= np.ptp(px[:, 0]) + 10 and y1 - y0 <= np.ptp(px[:, 1]) + 10
