"""SIGKILL during recording: every file stays readable up to the last sync."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader

from chasecam.link.tlog import read_tlog
from chasecam.record import Recording, find_recordings

HELPER = Path(__file__).parents[1] / "helpers" / "record_crash.py"
SRC = Path(__file__).parents[2] / "src"
KILLS = 20


def _mcap_package_messages(path: Path) -> int:
    """Messages the ``mcap`` package's own stream reader yields before the cut (in file
    order: sorting by log time would read to the end first)."""
    n = 0
    with open(path, "rb") as f:
        try:
            for _ in NonSeekingReader(f).iter_messages(log_time_order=False):
                n += 1
        except Exception:  # noqa: BLE001 - the cut-off tail of a killed writer
            pass
    return n


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    out = tmp_path_factory.mktemp("killed")
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run(
        [sys.executable, str(HELPER), str(out), str(KILLS), "17"],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return [json.loads(line) for line in proc.stdout.splitlines()]


def test_twenty_children_were_killed_by_sigkill_at_random_times(killed: list[dict]) -> None:
    assert len(killed) == KILLS
    assert all(os.WIFSIGNALED(k["status"]) for k in killed)
    assert all(os.WTERMSIG(k["status"]) == signal.SIGKILL for k in killed)
    assert len({round(k["after_s"], 3) for k in killed}) == KILLS


def test_every_record_up_to_the_last_sync_is_present_after_sigkill(killed: list[dict]) -> None:
    synced_runs = 0
    for k in killed:
        (folder,) = find_recordings(Path(k["dir"]))
        rec = Recording(folder)
        assert rec.summary() is None  # no clean end
        syncs = rec.syncs()
        counts = rec.counts()  # reads to the cut; never raises
        tlog = sum(1 for _ in read_tlog(rec.tlog))
        frames = rec.frame_index()
        if not syncs:
            continue
        synced_runs += 1
        last = syncs[-1]
        for channel, n in last["channels"].items():
            assert counts[channel] >= n, (folder, channel)
        assert sum(counts.values()) >= last["messages"]
        assert tlog >= last["tlog_packets"]
        assert len(frames) >= last["frames"]
        # every synced frame decodes (the exact pixels where recorded, else the JPEG)
        for seq in sorted(frames)[: last["frames"]]:
            img = rec.frame_image(seq)
            assert img is not None and img.shape == (480, 640, 3)
        (seg,) = rec.segments()
        assert _mcap_package_messages(seg) >= last["messages"]
    assert synced_runs >= KILLS // 2


def test_mavlogdump_reads_a_killed_recordings_tlog(killed: list[dict]) -> None:
    mavlogdump = Path(sys.executable).with_name("mavlogdump.py")
    for k in killed[:: KILLS // 4]:
        (folder,) = find_recordings(Path(k["dir"]))
        rec = Recording(folder)
        proc = subprocess.run(
            [sys.executable, str(mavlogdump), "--format", "json", str(rec.tlog)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert proc.returncode == 0, proc.stderr[-1000:]
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        assert len(lines) == sum(1 for _ in read_tlog(rec.tlog))
