"""Closed loop with the multi-target tracker in the companion, scored from simulator truth.

The 20-seed sweeps are in benchmarks/bench_mot.py; these are their 1-seed versions.
"""

import dataclasses

import numpy as np
import pytest

from chasecam.app.run_sim import run
from chasecam.app.scenario import load_scenario
from chasecam.bench.mot import RunCapture, crossing_lookalikes

SHIRT_UP_M = 0.155 * 1.75


def _run(sc, seed, duration_s):
    box = {}

    def on_start(bus, companion):
        box["cap"] = RunCapture(bus, companion.select_subject, companion.tracker)

    metrics, companion, _ = run(sc, seed, duration_s, on_start=on_start)
    return metrics, box["cap"], companion


@pytest.mark.slow
def test_walk_keeps_the_subject_in_frame_with_one_identity_and_high_mota():
    metrics, cap, companion = _run(load_scenario("walk"), 1, 45.0)
    res = cap.result(2.0, SHIRT_UP_M, start_s=20.0)
    assert metrics.in_frame_pct >= 95.0
    assert cap.chosen is not None
    assert res.mota >= 0.9 and res.subject_id_switches == 0 and res.subject_distinct_ids == 1
    assert res.subject_flag_correct_pct >= 95.0
    assert companion.tracker.totals.invalid == 0


@pytest.mark.slow
def test_crowd_of_red_look_alikes_crossing_the_subject_does_not_steal_its_identity():
    sc = load_scenario("walk")
    subj = dataclasses.replace(sc.actors[0], turn_max_deg=20.0)
    # the crowd scenario of benchmarks/bench_mot.py, seed 1: five look-alikes crossing
    la = crossing_lookalikes(subj, (22.0, 30.0, 38.0, 46.0, 54.0), np.random.default_rng(1001))
    metrics, cap, _ = _run(dataclasses.replace(sc, actors=[subj, *la]), 1, 60.0)
    res = cap.result(2.0, SHIRT_UP_M, start_s=20.0)
    assert metrics.in_frame_pct >= 95.0
    assert res.subject_id_switches == 0 and res.subject_distinct_ids == 1
    assert res.subject_flag_correct_pct >= 95.0
