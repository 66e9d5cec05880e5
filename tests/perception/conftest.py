"""Shared fixtures: one short rendered walk video (real MP4 + truth sidecar) per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from chasecam.app.cmd_detect import eval_scenario, render_eval_video


@pytest.fixture(scope="session")
def walk_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four seconds of the walk chase (seed 3) once the subject is acquired, as MP4."""
    out = tmp_path_factory.mktemp("video") / "walk.mp4"
    render_eval_video(eval_scenario("walk"), 3, out, start_s=21.0, end_s=25.0)
    return out


@pytest.fixture(scope="session")
def close_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four seconds of the walk chase (seed 3) filmed through a 30° zoom lens, as MP4."""
    out = tmp_path_factory.mktemp("video") / "close.mp4"
    render_eval_video(eval_scenario("close"), 3, out, start_s=21.0, end_s=25.0, video_hfov_deg=30.0)
    return out
