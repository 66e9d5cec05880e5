"""Where a tracked ground object lands after the vehicle's navigation frame jumps.

An EKF position reset moves the vehicle's *estimated* position by a step ``d`` (NED, m)
while nothing truly moves. Every later camera observation is computed from the new
estimate: the same camera ray, now cast from ``v₁ = v₀ + d``, intersected with the same
ground model (which is fixed in the frame about home). So a ground object's next
observation is not at ``p + d``:

- horizontally, the ray's foot moves with the vehicle (``d_h``), and
- a vertical step changes the camera's height above the object, so the intersection
  slides along the ray: the horizontal offset from the vehicle scales by
  ``s = h₁ / h₀``, with ``h₀ = p_z − v₀_z`` and ``h₁ = p_z − v₁_z`` (down positive);
- the object's height stays where the ground model puts it.

That is ``p' = v₁ + s (p − v₀)`` horizontally and ``p'_z = p_z``: exact for flat ground
(the object's own height as the local plane, first order over terrain). A 0.8 m height
step at 11 m above a subject 27 m away moves its observation 1.9 m farther than ``d``;
shifting by ``d`` instead also puts the track 0.8 m off the ground, a miss the tracker
answers with a vertical velocity of tens of m/s (drone-glitch, seed 1, 62.3 s).

Seen from the hovering-ish vehicle the object's apparent horizontal velocity relative
to the vehicle scales by ``s`` as well (acceleration too). Objects not at least
``min_height_m`` below the vehicle before and after (no ground intersection made them)
move by the full ``d``. The map is returned with its Jacobian J, for ``P' = J P Jᵀ``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MIN_HEIGHT_M = 1.0


def reset_transform(
    x: FloatArray,
    delta_ned_m: FloatArray,
    from_ned_m: FloatArray | None = None,
    vel_ned_m_s: FloatArray | None = None,
    min_height_m: float = MIN_HEIGHT_M,
) -> tuple[FloatArray, FloatArray]:
    """States after a navigation-frame step, and the map's Jacobian.

    Parameters
    ----------
    x : ndarray, shape (N, d)
        Track states, d ≥ 6: position NED m, velocity m/s, [acceleration m/s²].
    delta_ned_m : ndarray, shape (3,)
        The vehicle's estimated position step (new − old), NED m.
    from_ned_m : ndarray, shape (3,), optional
        The vehicle's estimated position just before the step (old frame), NED m.
        Without it every state moves by ``delta_ned_m`` (a plain translation).
    vel_ned_m_s : ndarray, shape (3,), optional
        The vehicle's velocity, NED m/s (default 0): the part of a track's velocity that
        does not scale.
    min_height_m : float
        How far below the vehicle an object must be to be treated as on the ground, m.

    Returns
    -------
    x_new : ndarray, shape (N, d)
    J : ndarray, shape (N, d, d)
        ∂x_new/∂x per row.
    """
    x = np.asarray(x, dtype=float)
    n, dim = x.shape
    d = np.asarray(delta_ned_m, dtype=float).reshape(3)
    J = np.broadcast_to(np.eye(dim), (n, dim, dim)).copy()
    xn = x.copy()
    if from_ned_m is None or not n:
        xn[:, :3] += d
        return xn, J
    v0 = np.asarray(from_ned_m, dtype=float).reshape(3)
    v1 = v0 + d
    vv = np.zeros(2) if vel_ned_m_s is None else np.asarray(vel_ned_m_s, float).reshape(3)[:2]
    h0 = x[:, 2] - v0[2]
    h1 = x[:, 2] - v1[2]
    ground = (h0 >= min_height_m) & (h1 >= min_height_m)
    xn[~ground, :3] += d
    g = ground.nonzero()[0]
    if not len(g):
        return xn, J
    s = h1[g] / h0[g]
    ds_dz = d[2] / h0[g] ** 2  # ∂s/∂p_z = (h₀ − h₁)/h₀² = d_z/h₀²
    r = x[g, :2] - v0[:2]
    xn[g, :2] = v1[:2] + s[:, None] * r
    J[g, 0, 0] = J[g, 1, 1] = s
    J[g, :2, 2] = r * ds_dz[:, None]
    u = x[g, 3:5] - vv
    xn[g, 3:5] = vv + s[:, None] * u
    J[g, 3, 3] = J[g, 4, 4] = s
    J[g, 3:5, 2] = u * ds_dz[:, None]
    if dim >= 9:  # constant-acceleration model: horizontal acceleration scales too
        a = x[g, 6:8]
        xn[g, 6:8] = s[:, None] * a
        J[g, 6, 6] = J[g, 7, 7] = s
        J[g, 6:8, 2] = a * ds_dz[:, None]
    return xn, J


def transform_cov(J: FloatArray, P: FloatArray) -> FloatArray:
    """``J P Jᵀ`` per row, exactly symmetric: J, P (N, d, d)."""
    out = J @ P @ J.swapaxes(1, 2)
    return 0.5 * (out + out.swapaxes(1, 2))
