"""``chasecam world --record``: the world's truth of a cross-process run, on its own channels
in a recording, scores the same as its truth file (``chasecam score DIR`` = ``score TRUTH``).

Real processes over loopback UDP: our vehicle (``chasecam sitl --no-world``) and the world
watching it; about 15 s of wall time once both run.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from fly_harness import CHASECAM, ROOT, free_tcp_port, free_udp_port, spawn, stop, wait_for

from chasecam.msgs import topics as T
from chasecam.record import Recording, find_recordings

pytestmark = pytest.mark.slow


def _score(target: Path, scenario: Path, out: Path) -> dict[str, float]:
    r = subprocess.run(
        [*CHASECAM, "score", str(target), "--scenario", str(scenario), "--json", str(out),
         "--quiet"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_the_worlds_recording_scores_the_same_as_its_truth_file(tmp_path: Path) -> None:
    sc = yaml.safe_load((ROOT / "scenarios" / "walk.yaml").read_text())
    sc["scoring"] = {"warmup_s": 2.0}  # a short run still scores frames
    scenario = tmp_path / "walk-short.yaml"
    scenario.write_text(yaml.safe_dump(sc))
    port, cam = free_udp_port(), free_tcp_port()
    truth, recs = tmp_path / "run.truth.jsonl", tmp_path / "recordings"
    sitl = spawn(
        ["sitl", "--no-world", "--speedup", "1", "--seed", "1",
         "--out", f"udpout:127.0.0.1:{port}"],
        tmp_path / "sitl.log",
    )  # fmt: skip
    world = spawn(
        ["world", "--vehicle", f"udpin:127.0.0.1:{port}", "--scenario", str(scenario),
         "--http", f"127.0.0.1:{cam}", "--truth", str(truth), "--record", str(recs)],
        tmp_path / "world.log",
    )  # fmt: skip
    try:
        started = wait_for(lambda: truth.is_file() and '"frame"' in truth.read_text(), 90.0)
        assert started, (tmp_path / "world.log").read_text()[-2000:]
        time.sleep(10.0)
    finally:
        assert stop(world, timeout_s=60.0) == 0, (tmp_path / "world.log").read_text()[-2000:]
        stop(sitl)
    (folder,) = find_recordings(recs)
    rec = Recording(folder)
    assert rec.meta["source"] == "world" and (folder / "scenario.yaml").is_file()
    names = {name for name, _, _ in rec.messages({T.TRUTH_FRAME.name, T.TRUTH_WORLD.name})}
    assert names == {T.TRUTH_FRAME.name, T.TRUTH_WORLD.name}, names
    from_truth = _score(truth, scenario, tmp_path / "a.json")
    from_rec = _score(folder, scenario, tmp_path / "b.json")
    assert from_truth["frames"] > 100, from_truth
    differ = {
        k: (v, from_rec.get(k)) for k, v in from_truth.items() if not _same(v, from_rec.get(k))
    }
    assert not differ, differ
