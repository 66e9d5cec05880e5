"""Appearance: the detector's descriptor per track, and the one distance between two.

A descriptor is a non-negative vector made of ``P`` parts of equal length (the colour
detector's: head, shirt and trousers histograms, :mod:`chasecam.perception.parts`; any
other length is one part). Each part is normalised to unit sum; a part that is all zero
(not seen: cut by the image's edge) is no evidence. Two rows are compared part by part
by the squared Hellinger distance H²ₚ = 1 − Σ √(aₖ bₖ) ∈ [0, 1] (1 − the Bhattacharyya
coefficient of the two histograms, so it sits beside the geometric Bhattacharyya
distance), and the distance is the mean over the parts both have:

    D = (1/|S|) Σ_{p ∈ S} H²ₚ,   S = parts present in both rows.

Two riders in the same shirt but other helmets or shorts differ in one part of three:
D ≈ ⅓ (where a single shirt histogram said 0). Rows without any part (or of another
length) have distance 0 to everything: no evidence either way. :func:`distance_matrix`
is the one formula that association (its cost and gate) and re-identification (the
subject's template against the candidates) both use.

A track keeps a running mean of its descriptors, part by part (:func:`blend`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
#: Part length of the colour detector's descriptor (chasecam.perception.parts.BINS);
#: a row of PART_COUNT · PART_BINS values is read as that many parts. (Tracking does not
#: import perception: the layout is the contract, checked by tests/tracking/test_appearance.)
PART_BINS = 11
PART_COUNT = 3


def n_parts(dim: int) -> int:
    """How many parts a descriptor of length ``dim`` has (the body layout, else one)."""
    return PART_COUNT if dim == PART_COUNT * PART_BINS else 1


def descriptor_rows(
    descs: list[NDArray[np.float64] | None] | FloatArray | None, m: int, dim: int
) -> FloatArray:
    """(m, dim) rows, each part unit-sum (absent parts 0), from a list (entries may be
    None) or an (m, dim) array.

    Rows that are absent, of another length, negative, non-finite or all zero are NaN.
    """
    if descs is None or len(descs) != m:
        return np.full((m, dim), np.nan)
    if isinstance(descs, np.ndarray):
        if descs.shape != (m, dim):
            return np.full((m, dim), np.nan)
        arr = descs.astype(np.float64, copy=True)
        if m and np.isnan(arr[:, 0]).all():
            return arr
    else:
        arr = np.full((m, dim), np.nan)
        for i, d in enumerate(descs):
            if d is not None and d.shape == (dim,):
                arr[i] = d
    p = n_parts(dim)
    parts = arr.reshape(m, p, dim // p)
    s = parts.sum(axis=2, keepdims=True)
    with np.errstate(invalid="ignore"):
        row_ok = np.isfinite(arr).all(axis=1) & (arr >= 0).all(axis=1) & (arr.sum(axis=1) > 0)
    out = np.where(s > 0, parts / np.where(s > 0, s, 1.0), 0.0).reshape(m, dim)
    out[~row_ok] = np.nan
    return out


def distance_matrix(tracks: FloatArray, obs: FloatArray) -> FloatArray:
    """Appearance distances D (N, M) ∈ [0, 1] between rows (see the module docstring);
    0 where either row is NaN or they share no part."""
    n, m = len(tracks), len(obs)
    dim = tracks.shape[1] if tracks.ndim == 2 else 0
    if not n or not m or dim == 0 or obs.shape[1] != dim:
        return np.zeros((n, m))
    p = n_parts(dim)
    ta = np.sqrt(np.nan_to_num(tracks, nan=0.0)).reshape(n, p, dim // p)
    ob = np.sqrt(np.nan_to_num(obs, nan=0.0)).reshape(m, p, dim // p)
    bc = np.einsum("npk,mpk->nmp", ta, ob)  # Bhattacharyya coefficient per part
    both = (ta.sum(axis=2) > 0)[:, None, :] & (ob.sum(axis=2) > 0)[None, :, :]
    k = both.sum(axis=2)
    h2 = np.where(both, np.clip(1.0 - bc, 0.0, 1.0), 0.0).sum(axis=2)
    return np.where(k > 0, h2 / np.maximum(k, 1), 0.0)


def blend(track_rows: FloatArray, obs_rows: FloatArray, rate: float) -> FloatArray:
    """Running mean per part: (1 − rate)·track + rate·obs where both have the part; the
    observation's part where the track has none; the track's where the observation has
    none (a NaN row has none)."""
    n, dim = track_rows.shape
    if n == 1 and not math.isfinite(obs_rows[0, 0]):
        return track_rows
    p = n_parts(dim)
    t = np.nan_to_num(track_rows, nan=0.0).reshape(n, p, dim // p)
    o = np.nan_to_num(obs_rows, nan=0.0).reshape(n, p, dim // p)
    have_t = t.sum(axis=2, keepdims=True) > 0
    have_o = o.sum(axis=2, keepdims=True) > 0
    both = have_t & have_o
    mixed = np.where(both, (1.0 - rate) * t + rate * o, np.where(have_o, o, t))
    mixed = mixed.reshape(n, dim)
    none = ~(have_t | have_o).any(axis=1)[:, 0]
    mixed[none] = np.nan
    return mixed
