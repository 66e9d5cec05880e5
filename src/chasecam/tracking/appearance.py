"""Appearance: the detector's descriptor (e.g. the colour blob's hue histogram) per track.

A descriptor is a non-negative vector; it is normalised to unit sum and compared by the
squared Hellinger distance H² = 1 − Σ √(aᵢ bᵢ) ∈ [0, 1] (0 identical, 1 disjoint), which
is 1 − the Bhattacharyya coefficient of the two histograms, so it sits naturally beside
the geometric Bhattacharyya distance. A track keeps a running mean of its descriptors.
Observations or tracks without a descriptor (or with one of a different length) get
distance 0: no evidence either way.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def descriptor_rows(descs: list[NDArray[np.float64] | None], dim: int) -> FloatArray:
    """Stack descriptors into (M, dim) unit-sum rows; NaN rows where absent or unusable."""
    out = np.full((len(descs), dim), np.nan)
    for i, d in enumerate(descs):
        if d is None or d.shape != (dim,):
            continue
        s = float(d.sum())
        if s > 0 and np.all(np.isfinite(d)) and np.all(d >= 0):
            out[i] = d / s
    return out


def hellinger_sq_matrix(tracks: FloatArray, obs: FloatArray) -> FloatArray:
    """Squared Hellinger distances (N, M) between unit-sum rows; 0 where either is NaN."""
    ta = np.sqrt(np.nan_to_num(tracks, nan=0.0))
    ob = np.sqrt(np.nan_to_num(obs, nan=0.0))
    h2 = 1.0 - ta @ ob.T
    have = np.isfinite(tracks[:, 0])[:, None] & np.isfinite(obs[:, 0])[None, :]
    return np.where(have, np.clip(h2, 0.0, 1.0), 0.0)


def blend(track_rows: FloatArray, obs_rows: FloatArray, rate: float) -> FloatArray:
    """Running mean: (1 − rate)·track + rate·obs, taking obs where the track has none."""
    have_t = np.isfinite(track_rows[:, :1])
    have_o = np.isfinite(obs_rows[:, :1])
    mixed = (1.0 - rate) * track_rows + rate * obs_rows
    return np.where(have_t & have_o, mixed, np.where(have_o, obs_rows, track_rows))
