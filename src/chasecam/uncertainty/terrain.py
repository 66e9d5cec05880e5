"""Cone–terrain intersection: the bearing meets a height map with its own σ (DESIGN §3).

The terrain is a callable ``height_fn(north_m, east_m) → height up, m`` in the local NED
frame. The first crossing along the line of sight is bracketed by marching out from the
apex, refined by a safeguarded Newton iteration on the terrain's tangent plane, and the
observation is the cone's intersection with that tangent plane.
"""

from __future__ import annotations

import numpy as np

from chasecam.uncertainty._linalg import FloatArray
from chasecam.uncertainty.cone import (
    BearingCone,
    GradientFn,
    HeightFn,
    NoObservation,
    NoObservationReason,
    _positive,
)
from chasecam.uncertainty.gaussian import InfoGaussian


def intersect_height_map(
    cone: BearingCone,
    height_fn: HeightFn,
    height_sigma_m: float,
    *,
    gradient_fn: GradientFn | None = None,
    height_above_ground_m: float = 0.0,
    grad_step_m: float = 0.5,
    march_step_m: float = 1.0,
    max_range_m: float = 5000.0,
    tol_m: float = 1e-3,
    max_iter: int = 50,
) -> InfoGaussian | NoObservation:
    """Intersect a cone with terrain; see :meth:`BearingCone.intersect_height_map`."""
    sigma_h = _positive(height_sigma_m, "height_sigma_m")
    c, a = cone.apex_m, cone.axis

    def gap(s: float) -> float:
        # f(s) = x_D + h(x_N, x_E) + h_agl: negative above the surface
        x = c + s * a
        return float(x[2] + height_fn(x[0], x[1]) + height_above_ground_m)

    def grad(north: float, east: float) -> tuple[float, float]:
        if gradient_fn is not None:
            gn, ge = gradient_fn(north, east)
            return float(gn), float(ge)
        st = grad_step_m
        gn = (height_fn(north + st, east) - height_fn(north - st, east)) / (2 * st)
        ge = (height_fn(north, east + st) - height_fn(north, east - st)) / (2 * st)
        return float(gn), float(ge)

    def tangent_plane(s: float) -> tuple[FloatArray, float]:
        # x_D + h(p) + ∇h·(x_NE − p_NE) + h_agl = 0  ⇔  n·x = offset
        p = c + s * a
        gn, ge = grad(p[0], p[1])
        h = float(height_fn(p[0], p[1])) + height_above_ground_m
        return np.array([gn, ge, 1.0]), -h + gn * p[0] + ge * p[1]

    if not gap(0.0) < 0.0:
        return NoObservation(
            NoObservationReason.BEHIND_CAMERA, "the camera is at or below the surface"
        )
    lo, hi = 0.0, march_step_m
    while gap(hi) < 0.0:
        lo, hi = hi, hi + max(march_step_m, 0.02 * hi)
        if hi > max_range_m:
            return NoObservation(
                NoObservationReason.NO_INTERSECTION,
                f"ray stays above the terrain for {max_range_m:.0f} m",
            )
    s = hi
    for _ in range(max_iter):
        n_raw, offset = tangent_plane(s)
        n_a = float(n_raw @ a)
        newton = (offset - float(n_raw @ c)) / n_a if abs(n_a) > 1e-12 else np.nan
        # safeguard: bisect whenever Newton's step leaves the bracket
        s_new = newton if lo < newton < hi else 0.5 * (lo + hi)
        if gap(s_new) < 0.0:
            lo = s_new
        else:
            hi = s_new
        if abs(s_new - s) < tol_m or hi - lo < tol_m:
            n_raw, offset = tangent_plane(s_new)
            # vertical σ_h moves the plane by σ_h·n̂_D = σ_h/|n_raw| along its unit normal
            return cone.intersect_plane(n_raw, offset, sigma_h / float(np.linalg.norm(n_raw)))
        s = s_new
    return NoObservation(
        NoObservationReason.NO_CONVERGENCE, f"terrain iteration did not settle in {max_iter}"
    )
