"""Observations that may be two objects: look-alikes seen as one merged blob.

When two people in the same colours come within a body width of each other in the
image, the colour detector sees one blob whose centroid lies somewhere between them.
The global assignment gives that observation to one of their tracks (the *owner*) and
the other gets nothing. Updating the owner with it drags the owner's estimate towards
the centroid, so when the two part, the owner sits between them and the assignment can
hand each track the other's observation: an identity switch.

A merged blob is recognised as an observation assigned to a confirmed track that also
lies in the gate of another confirmed track that got nothing this step, whose prediction
is within ``merge_radius_m`` of it. Two treatments (``TrackerConfig.merged_blob``):

- ``hold`` (default): the blob updates neither track. Both keep their predictions —
  position and velocity — through the merge, and are marked seen (not coasting: they
  stay reported and are not deleted for want of updates), because the blob says both
  are there without saying where each is. Their uncertainty grows with the process
  noise until they part; a merge long enough to grow it past ``max_pos_sigma_m`` still
  ends the track.
- ``widen``: the owner is updated with the blob's covariance widened to 4R + s sᵀ
  (s the separation of the two predictions), the other coasts.

On the crowd recordings of seeds 1–10 replayed through the tracker (docs/tracking.md),
``hold`` cut the subject's identity switches from 29 to 10 and raised MOTA from 0.898
to 0.950.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from chasecam.tracking import kernels

if TYPE_CHECKING:
    from chasecam.tracking.association import Association
    from chasecam.tracking.tracker import TrackTable

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def merged_pairs(
    T: TrackTable, a: Association, hit: NDArray[np.bool_], z: FloatArray, radius_m: float
) -> tuple[IntArray, IntArray, IntArray]:
    """(owner rows, other rows, observation indices) of the probable merged blobs.

    ``hit`` marks the rows assigned this step. Each returned triple is one gated pair
    (other track, observation) whose observation was assigned to a confirmed owner while
    the other, confirmed, got nothing, and whose prediction lies within ``radius_m``
    (horizontally) of the observation.
    """
    empty = np.zeros(0, dtype=np.intp)
    if not len(a.pair_t) or hit.all():
        return empty, empty, empty
    return kernels.compiled().merged_blobs(  # one compiled pass over the gated pairs
        a.pair_t, a.pair_o, a.track_idx, a.obs_idx, hit, T.confirmed, T.x, z, radius_m
    )


def widened(
    T: TrackTable, R: FloatArray, own: IntArray, other: IntArray, obs: IntArray
) -> FloatArray:
    """R with each merged blob's covariance widened to 4R + s sᵀ (``widen``)."""
    if not len(obs):
        return R
    sep = T.x[own, :3] - T.x[other, :3]
    R = R.copy()
    R[obs] = 4.0 * R[obs] + sep[:, :, None] * sep[:, None, :]
    return R
