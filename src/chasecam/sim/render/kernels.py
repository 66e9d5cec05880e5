"""Compiled (numba) loops for the renderer's per-frame geometry.

A frame's geometry is a few dozen boxes and a few hundred height-map rays: numpy spends
most of its time there on the overhead of ~100 small array operations, not on arithmetic.
These loops do the same arithmetic in one pass. They are plain Python here; :func:`compiled`
gives them compiled by numba (``cache=True``: compiled once, then loaded from
``__pycache__``). Each mirrors a numpy formulation, and ``tests/sim/test_render_kernels.py``
checks it against that formulation.

- :func:`project_boxes`: boxes posed in the camera, projected, shrunk by the raster edge,
  culled (back faces, off-image boxes, sub-pixel slivers, covered tops) and shaded.
- :func:`march_rays`: height-map rays marched to their first ground crossing and refined
  (regula falsi), on the hills of :class:`chasecam.sim.world.Terrain`.
- :func:`trees_in_view`, :func:`canopy_discs`: which trees may show, and their canopies as
  polygons.
- :func:`truth_geometry`: the truth centres and corner extents through the real lens.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

# Faces of a box by corner index (corners: 0–3 bottom, 4–7 top; see bodies.box_corners),
# and the box's outward face normals when it faces north (x, y, z NED): bottom, top, left,
# forward, right, back.
FACES = np.array(
    [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)],
    np.int64,
)
BASE_NORMALS = np.array(
    [
        (0.0, 0.0, 1.0),
        (0.0, 0.0, -1.0),
        (0.0, -1.0, 0.0),
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (-1.0, 0.0, 0.0),
    ]
)

_HELPERS = ("_hills", "_project")  # compiled first: the kernels call them
_KERNELS = ("project_boxes", "march_rays", "trees_in_view", "canopy_discs", "truth_geometry")
_compiled: SimpleNamespace | None = None


def compiled() -> SimpleNamespace:
    """The compiled kernels (attributes named as the functions here).

    numba is imported, and the loops compiled or loaded from the cache, on first use, so
    that processes that never render (most CLI commands) do not pay for it.
    """
    global _compiled
    if _compiled is None:
        import numba

        jit = numba.njit(cache=True, nogil=True, error_model="numpy")
        g = globals()
        for name in _HELPERS:
            g[name] = jit(g[name])
        _compiled = SimpleNamespace(**{name: jit(g[name]) for name in _KERNELS})
    return _compiled


def project_boxes(
    corners,
    heading,
    bgr,
    cam_pos,
    R_CN,
    t,
    top_hidden,
    cam,
    light,
    faces,
    base_normals,
):  # pragma: no cover - compiled
    """Project, cull and shade P boxes in one pass.

    Parameters
    ----------
    corners : (P, 8, 3) float64
        Box corners, NED m.
    heading : (P,) float64
        Each box's heading, rad (turns its face normals).
    bgr : (P, 3) float64
        Unshaded colours.
    cam_pos : (3,) float64
        Camera centre, NED m.
    R_CN, t : (3, 3), (3,) float64
        NED→camera rotation and translation.
    top_hidden : (P,) bool
        Boxes whose top face is never seen.
    cam : (9,) float64
        fx, fy, cx, cy (px), width, height (px), raster edge (px), near plane (m), the
        smallest face area drawn (px²).
    light : (3,) float64
        Direction the light travels, NED.
    faces, base_normals : (6, 4) int64, (6, 3) float64
        :data:`FACES`, :data:`BASE_NORMALS`.

    Returns
    -------
    pts (P, 6, 4, 2) int32, q8 (P, 8, 2) int32, visible (P, 6) bool, colours (P, 6, 3)
    int32, ok (P,) bool, depth (P,) float64, lo (P, 2), hi (P, 2) float64: as
    :meth:`chasecam.sim.render.scene.Scene.faces`.
    """
    P = corners.shape[0]
    fx, fy, cx, cy = cam[0], cam[1], cam[2], cam[3]
    W, H, edge, near, min_px2 = cam[4], cam[5], cam[6], cam[7], cam[8]
    pts = np.empty((P, 6, 4, 2), np.int32)
    q8 = np.empty((P, 8, 2), np.int32)
    visible = np.zeros((P, 6), np.bool_)
    colours = np.empty((P, 6, 3), np.int32)
    ok = np.empty(P, np.bool_)
    depth = np.empty(P)
    lo = np.empty((P, 2))
    hi = np.empty((P, 2))
    uv = np.empty((8, 2))
    for p in range(P):
        all_front = True
        for c in range(8):
            X, Y, Z = corners[p, c, 0], corners[p, c, 1], corners[p, c, 2]
            xc = R_CN[0, 0] * X + R_CN[0, 1] * Y + R_CN[0, 2] * Z + t[0]
            yc = R_CN[1, 0] * X + R_CN[1, 1] * Y + R_CN[1, 2] * Z + t[1]
            zc = R_CN[2, 0] * X + R_CN[2, 1] * Y + R_CN[2, 2] * Z + t[2]
            if not zc > near:
                all_front = False
            zs = max(zc, near)
            uv[c, 0] = fx * xc / zs + cx
            uv[c, 1] = fy * yc / zs + cy
        ok[p] = all_front
        for k in range(2):
            a, b = uv[0, k], uv[0, k]
            for c in range(1, 8):
                a = min(a, uv[c, k])
                b = max(b, uv[c, k])
            lo[p, k], hi[p, k] = a, b
        # Shrink the projection by the raster edge about its middle (see Scene.faces).
        for k in range(2):
            mid = 0.5 * (lo[p, k] + hi[p, k])
            scale = max(0.0, 1.0 - 2 * edge / max(hi[p, k] - lo[p, k], 1e-6))
            for c in range(8):
                q8[p, c, k] = np.int32(np.rint((mid + (uv[c, k] - mid) * scale) * 16))
        for f in range(6):
            for j in range(4):
                pts[p, f, j, 0] = q8[p, faces[f, j], 0]
                pts[p, f, j, 1] = q8[p, faces[f, j], 1]
        on_image = hi[p, 0] > -1 and lo[p, 0] < W + 1 and hi[p, 1] > -1 and lo[p, 1] < H + 1
        ch, sh = math.cos(heading[p]), math.sin(heading[p])
        mx, my, mz = 0.0, 0.0, 0.0
        for c in range(8):
            mx += corners[p, c, 0]
            my += corners[p, c, 1]
            mz += corners[p, c, 2]
        dx, dy, dz = mx / 8 - cam_pos[0], my / 8 - cam_pos[1], mz / 8 - cam_pos[2]
        depth[p] = dx * dx + dy * dy + dz * dz
        for f in range(6):
            bx, by, bz = base_normals[f, 0], base_normals[f, 1], base_normals[f, 2]
            nx, ny = ch * bx - sh * by, sh * bx + ch * by
            shade = 0.55 + 0.45 * max(0.0, -(nx * light[0] + ny * light[1] + bz * light[2]))
            for k in range(3):
                colours[p, f, k] = np.int32(min(255.0, bgr[p, k] * shade))
            if not (all_front and on_image) or (f == 1 and top_hidden[p]):
                continue
            fcx, fcy, fcz = 0.0, 0.0, 0.0
            for j in range(4):
                c = faces[f, j]
                fcx += 0.25 * corners[p, c, 0]
                fcy += 0.25 * corners[p, c, 1]
                fcz += 0.25 * corners[p, c, 2]
            fcx -= cam_pos[0]
            fcy -= cam_pos[1]
            fcz -= cam_pos[2]
            if not nx * fcx + ny * fcy + bz * fcz < 0:
                continue
            # Twice the quad's area: the cross product of its diagonals (px ×16 squared).
            d0x = float(pts[p, f, 2, 0] - pts[p, f, 0, 0])
            d0y = float(pts[p, f, 2, 1] - pts[p, f, 0, 1])
            d1x = float(pts[p, f, 3, 0] - pts[p, f, 1, 0])
            d1y = float(pts[p, f, 3, 1] - pts[p, f, 1, 1])
            visible[p, f] = abs(d0x * d1y - d0y * d1x) >= 2 * min_px2 * 256
    return pts, q8, visible, colours, ok, depth, lo, hi


def _hills(n_m, e_m, k):  # pragma: no cover - compiled
    """The hills' shape at (n, e) m before amplitude and offset (``Terrain.height_m``)."""
    return math.sin(k * n_m) * math.cos(0.7 * k * e_m) + 0.5 * math.sin(0.6 * k * (n_m + e_m) + 1.0)


def march_rays(d, cam_pos, h_lo, h_hi, amp_m, k_rad_m, steps, refine, max_m):  # pragma: no cover
    """Distance along each unit ray ``d`` (N, 3) NED to its first crossing of the hills.

    The ground lies in the slab ``h_lo`` ≤ height ≤ ``h_hi`` (m up): a ray enters it at
    t_in and is under all of it at t_out (both clipped to [0, ``max_m``]); ``steps``
    evenly spaced samples from t_in to t_out find the first one under the ground, then
    ``refine`` regula falsi steps inside its bracket. A ray that never gets under the
    ground ends at t_out. The height is that of ``Terrain.height_m`` for hills of
    amplitude ``amp_m`` and wavenumber ``k_rad_m`` (rad/m).
    """
    n = d.shape[0]
    out = np.empty(n)
    off = 0.5 * math.sin(1.0)
    k = k_rad_m
    for i in range(n):
        dz = max(d[i, 2], 1e-6)
        t_in = min(max((-h_hi - cam_pos[2]) / dz, 0.0), max_m)
        t_out = min(max((-h_lo - cam_pos[2]) / dz, 0.0), max_m)
        lo, f_lo, hi, f_hi = t_in, 0.0, t_out, 0.0
        hit = False
        for j in range(steps):
            s = t_in + (t_out - t_in) * (j / (steps - 1))
            pn, pe = cam_pos[0] + s * d[i, 0], cam_pos[1] + s * d[i, 1]
            h = math.sin(k * pn) * math.cos(0.7 * k * pe) + 0.5 * math.sin(
                0.6 * k * (pn + pe) + 1.0
            )
            f = cam_pos[2] + s * d[i, 2] + amp_m * (h - off)
            if f > 0:
                hi, f_hi, hit = s, f, True
                if j == 0:
                    lo, f_lo = s, f
                break
            lo, f_lo = s, f
        if not hit:
            out[i] = t_out
            continue
        for _ in range(refine):
            if not (f_hi > 0 and f_lo <= 0 and hi > lo):
                break
            mid = lo - f_lo * (hi - lo) / (f_hi - f_lo)
            pn, pe = cam_pos[0] + mid * d[i, 0], cam_pos[1] + mid * d[i, 1]
            h = math.sin(k * pn) * math.cos(0.7 * k * pe) + 0.5 * math.sin(
                0.6 * k * (pn + pe) + 1.0
            )
            f = cam_pos[2] + mid * d[i, 2] + amp_m * (h - off)
            if f > 0:
                hi, f_hi = mid, f
            else:
                lo, f_lo = mid, f
        out[i] = hi
    return out


def trees_in_view(canopy, height, cam):  # pragma: no cover - compiled
    """Which trees may show in the virtual image: their canopy centres ``canopy`` (T, 3)
    already in the camera frame, m, each seen within its ``height`` (T,) m of its centre.
    ``cam`` as in :func:`project_boxes`. Returns the indices (K,) int64."""
    fx, fy, cx, cy, W, H = cam[0], cam[1], cam[2], cam[3], cam[4], cam[5]
    keep = np.empty(canopy.shape[0], np.int64)
    n = 0
    for i in range(canopy.shape[0]):
        x, y, zc = canopy[i, 0], canopy[i, 1], canopy[i, 2]
        r = height[i]
        z = max(zc, 1e-3)
        u = fx * x / z + cx
        v = fy * y / z + cy
        rad = fx * r / z
        seen = zc > -r and u + rad > 0 and u - rad < W and v + rad > 0 and v - rad < H
        if seen or x * x + y * y + zc * zc < 4 * r * r:  # near trees: let the drawing clip
            keep[n] = i
            n += 1
    return keep[:n]


def canopy_discs(c, radius, cam, near, lit, rings, ring_sizes):  # pragma: no cover - compiled
    """Canopy discs (the outlines of spheres of ``radius`` (N,) m centred at ``c`` (N, 3),
    camera frame m) and their highlights as polygons of the ring fine enough for the
    largest disc; see :meth:`chasecam.sim.render.scene.Scene.canopies`.

    ``rings`` (R, n_max, 2) are unit circles of ``ring_sizes`` (R,) vertices (ascending),
    the first whose sag r(1 − cos(π/n)) ≤ 0.3 px for the largest radius r is used (else the
    last). Returns draw (N,) bool, discs and highlights (N, n, 2) int32 (px ×16) and boxes
    (N, 4) px (x0, y0, x1, y1); with nothing drawn, n is 0.
    """
    fx, fy, cx, cy, edge = cam[0], cam[1], cam[2], cam[3], cam[6]
    N = c.shape[0]
    draw = np.empty(N, np.bool_)
    u = np.empty(N)
    v = np.empty(N)
    rad = np.empty(N)
    r_max = -1.0
    for i in range(N):
        r = radius[i]
        z = c[i, 2]
        draw[i] = z > r + near
        zs = z if draw[i] else 1.0
        u[i] = fx * c[i, 0] / zs + cx
        v[i] = fy * c[i, 1] / zs + cy
        rad[i] = max(0.5, fx * r / math.sqrt(max(zs * zs - r * r, 1e-9)) - edge)
        if draw[i] and rad[i] > r_max:
            r_max = rad[i]
    if r_max < 0:
        return draw, np.empty((N, 0, 2), np.int32), np.empty((N, 0, 2), np.int32), np.empty((N, 4))
    ri = len(ring_sizes) - 1
    for j in range(len(ring_sizes)):
        if r_max * (1 - math.cos(math.pi / ring_sizes[j])) <= 0.3:
            ri = j
            break
    n = ring_sizes[ri]
    disc = np.empty((N, n, 2), np.int32)
    high = np.empty((N, n, 2), np.int32)
    box = np.empty((N, 4))
    for i in range(N):
        rs = rad[i]
        for k in range(n):
            ex, ey = rings[ri, k, 0], rings[ri, k, 1]
            disc[i, k, 0] = np.int32(np.rint(16 * (u[i] + rs * ex)))
            disc[i, k, 1] = np.int32(np.rint(16 * (v[i] + rs * ey)))
            high[i, k, 0] = np.int32(np.rint(16 * (u[i] + rs * (0.3 * lit[0] + 0.55 * ex))))
            high[i, k, 1] = np.int32(np.rint(16 * (v[i] + rs * (0.3 * lit[1] + 0.55 * ey))))
        box[i, 0], box[i, 1] = u[i] - rs - 1, v[i] - rs - 1
        box[i, 2], box[i, 3] = u[i] + rs + 1, v[i] + rs + 1
    return draw, disc, high, box


def _project(X, Y, Z, R_CN, t, lens):  # pragma: no cover - compiled
    """One NED point through the real lens (``PinholeCamera.project``): u, v px, z m."""
    xc = R_CN[0, 0] * X + R_CN[0, 1] * Y + R_CN[0, 2] * Z + t[0]
    yc = R_CN[1, 0] * X + R_CN[1, 1] * Y + R_CN[1, 2] * Z + t[1]
    zc = R_CN[2, 0] * X + R_CN[2, 1] * Y + R_CN[2, 2] * Z + t[2]
    zs = zc if zc > 0.01 else 1.0
    x, y = xc / zs, yc / zs
    k1, k2, p1, p2, k3 = lens[4], lens[5], lens[6], lens[7], lens[8]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return lens[0] * xd + lens[2], lens[1] * yd + lens[3], zc


def truth_geometry(centres, corners, starts, R_CN, t, lens, near):  # pragma: no cover
    """Per actor: its centre through the real lens and the extent of its box corners.

    Parameters
    ----------
    centres : (N, 3) float64
        Actor centres, NED m.
    corners : (P, 8, 3) float64
        All actors' box corners, NED m; actor k owns boxes ``starts[k]:starts[k + 1]``.
    R_CN, t : (3, 3), (3,) float64
        NED→camera rotation and translation.
    lens : (9,) float64
        fx, fy, cx, cy (px) and OpenCV's k1, k2, p1, p2, k3.
    near : float
        Corners nearer than this (camera depth, m) make ``all_front`` false.

    Returns
    -------
    centre_px (N, 2), centre in front (z > 1 cm) (N,) bool, corner extent lo, hi (N, 2) px
    and whether all the actor's corners are nearer than ``near`` (N,) bool.
    """
    N = centres.shape[0]
    cpx = np.empty((N, 2))
    front = np.empty(N, np.bool_)
    lo = np.empty((N, 2))
    hi = np.empty((N, 2))
    all_front = np.empty(N, np.bool_)
    for k in range(N):
        u, v, z = _project(centres[k, 0], centres[k, 1], centres[k, 2], R_CN, t, lens)
        cpx[k, 0], cpx[k, 1], front[k] = u, v, z > 0.01
        lo[k, 0] = lo[k, 1] = np.inf
        hi[k, 0] = hi[k, 1] = -np.inf
        zmin = np.inf
        for p in range(starts[k], starts[k + 1]):
            for c in range(8):
                u, v, z = _project(
                    corners[p, c, 0], corners[p, c, 1], corners[p, c, 2], R_CN, t, lens
                )
                lo[k, 0], hi[k, 0] = min(lo[k, 0], u), max(hi[k, 0], u)
                lo[k, 1], hi[k, 1] = min(lo[k, 1], v), max(hi[k, 1], v)
                zmin = min(zmin, z)
        all_front[k] = zmin > near
    return cpx, front, lo, hi, all_front
