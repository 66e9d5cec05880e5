"""Appearance: the detector's descriptor (e.g. the colour blob's hue histogram) per track.

A descriptor is a non-negative vector; it is normalised to unit sum and compared by the
squared Hellinger distance H² = 1 − Σ √(aᵢ bᵢ) ∈ [0, 1] (0 identical, 1 disjoint), which
is 1 − the Bhattacharyya coefficient of the two histograms, so it sits naturally beside
the geometric Bhattacharyya distance. A track keeps a running mean of its descriptors.
Observations or tracks without a descriptor (or with one of a different length) get
distance 0: no evidence either way.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def descriptor_rows(
    descs: list[NDArray[np.float64] | None] | FloatArray | None, m: int, dim: int
) -> FloatArray:
    """(m, dim) unit-sum rows from a list (entries may be None) or an (m, dim) array.

    Rows that are absent, of another length, negative, non-finite or all zero are NaN.
    """
    if descs is None or len(descs) != m:
        return np.full((m, dim), np.nan)
    if isinstance(descs, np.ndarray):
        if descs.shape != (m, dim):
            return np.full((m, dim), np.nan)
        arr = descs if descs.dtype == np.float64 else descs.astype(np.float64)
        if m == 1:  # the usual frame: the same arithmetic without the masks
            if math.isnan(arr[0, 0]):
                return arr
            total = float(arr[0].sum())
            if math.isfinite(total) and total > 0 and min(arr[0].tolist()) >= 0:
                return arr / total
            return np.full((1, dim), np.nan)
        if np.isnan(arr[:, 0]).all():
            return arr
    else:
        arr = np.full((m, dim), np.nan)
        for i, d in enumerate(descs):
            if d is not None and d.shape == (dim,):
                arr[i] = d
    s = arr.sum(axis=1, keepdims=True)
    good = np.isfinite(s) & (s > 0) & (arr.min(axis=1, keepdims=True) >= 0)
    return np.where(good, arr / np.where(good, s, 1.0), np.nan)


def hellinger_sq_matrix(tracks: FloatArray, obs: FloatArray) -> FloatArray:
    """Squared Hellinger distances (N, M) between unit-sum rows; 0 where either is NaN."""
    ta = np.sqrt(np.nan_to_num(tracks, nan=0.0))
    ob = np.sqrt(np.nan_to_num(obs, nan=0.0))
    h2 = 1.0 - ta @ ob.T
    have = np.isfinite(tracks[:, 0])[:, None] & np.isfinite(obs[:, 0])[None, :]
    return np.where(have, np.clip(h2, 0.0, 1.0), 0.0)


def blend(track_rows: FloatArray, obs_rows: FloatArray, rate: float) -> FloatArray:
    """Running mean: (1 − rate)·track + rate·obs, taking obs where the track has none."""
    if len(obs_rows) == 1 and len(track_rows) == 1:  # one track: decide on the scalars
        if not math.isfinite(obs_rows[0, 0]):
            return track_rows
        if not math.isfinite(track_rows[0, 0]):
            return obs_rows.copy()
        return (1.0 - rate) * track_rows + rate * obs_rows
    have_o = np.isfinite(obs_rows[:, :1])
    if not have_o.any():
        return track_rows
    have_t = np.isfinite(track_rows[:, :1])
    mixed = (1.0 - rate) * track_rows + rate * obs_rows
    return np.where(have_t & have_o, mixed, np.where(have_o, obs_rows, track_rows))
