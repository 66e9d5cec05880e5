"""The CV model against real pedestrians and bikers (Stanford Drone Dataset, read in place).

Skips cleanly when the external data are absent; CHASECAM_SDD may point elsewhere.
The full check over every track is benchmarks/bench_sdd.py.
"""

import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.stats import chi2

from chasecam.tracking import ConstantVelocity, kalman_update

ROOT = Path(os.environ.get("CHASECAM_SDD", "/work/shared/data/sdd"))
VIDEO = ROOT / "deathCircle" / "video2" / "annotations.txt"


def _tracks(n_max=40):
    scale = yaml.safe_load((ROOT / "estimated_scales.yaml").read_text())["deathCircle"]["video2"]
    rows = {}
    for line in VIDEO.read_text().splitlines():
        p = line.split()
        if len(p) >= 10 and p[6] == "0" and int(p[5]) % 3 == 0:
            c = [(float(p[1]) + float(p[3])) / 2, (float(p[2]) + float(p[4])) / 2]
            rows.setdefault(int(p[0]), []).append((int(p[5]), *c))
    out = []
    for r in rows.values():
        a = np.array(sorted(r))
        if len(a) >= 40 and np.all(np.diff(a[:, 0]) == 3):
            out.append(a[:, 1:] * float(scale["scale"]))
    return out[:n_max]


@pytest.mark.skipif(not VIDEO.is_file(), reason=f"SDD annotations not found under {ROOT}")
def test_cv_filter_predicts_real_movement_better_than_plain_extrapolation_and_honestly():
    rng = np.random.default_rng(0)
    model, R, dt = ConstantVelocity(1.0), np.eye(3) * 0.09, 0.1
    err_kf, err_plain, nees = [], [], []
    tracks = _tracks()
    assert len(tracks) >= 10
    for true in tracks:
        z = true + rng.normal(0, 0.3, true.shape)
        x = np.array([z[0, 0], z[0, 1], 0, 0, 0, 0])
        P = np.diag([0.09, 0.09, 0.09, 16, 16, 0.25])
        for k in range(1, len(true) - 10):
            x, P = model.predict(x, P, dt)
            x, P, _ = kalman_update(x, P, np.array([z[k, 0], z[k, 1], 0.0]), R)
            if k >= 10:
                xp, Pp = model.predict(x, P, 1.0)
                e = xp[:2] - true[k + 10]
                err_kf.append(np.linalg.norm(e))
                err_plain.append(np.linalg.norm(2 * z[k] - z[k - 10] - true[k + 10]))
                nees.append(e @ np.linalg.solve(Pp[:2, :2], e))
    assert np.mean(err_kf) < 0.85 * np.mean(err_plain)
    coverage = np.mean(np.array(nees) <= chi2.ppf(0.95, 2))
    assert 0.8 <= coverage <= 1.0 and 1.0 <= np.mean(nees) <= 4.0
