"""Geofence geometry: an inclusion region, exclusion zones, the shortest detour (DESIGN §6).

Horizontal only, in local NE metres about home; numpy, no geometry library (the shapes
are a few dozen vertices and every query is a handful of vectorised segment tests).

Every shape becomes a polygon with the margin already applied, made *conservative*:

- an inclusion polygon is offset inward by the margin (each edge moved in along its
  normal, consecutive edges intersected: exact for convex corners, and at a reflex
  corner every point of the offset edges is still at least the margin from the corner);
- an inclusion circle becomes the regular polygon inscribed in the circle of radius
  ``r − margin`` (inside it);
- an exclusion polygon is offset outward by the margin, an exclusion circle becomes the
  regular polygon circumscribed about the circle of radius ``r + margin`` (around it).

So "inside every inclusion polygon and outside every exclusion polygon" (``allowed``)
implies "inside the fence minus its margin". ArduPilot's semantics (AC_PolyFence_loader):
the vehicle must be inside *every* inclusion fence and outside every exclusion fence.

- ``clamp``: the nearest allowed point. It lies on the boundary of the allowed region: a
  projection onto an edge, a vertex, or a crossing of two shapes' edges; all are tried.
- ``segment_clear``: whether the straight path a → b stays allowed (the path is cut at
  every edge crossing, and the middle of each piece tested), not only its end points.
- ``path``: the shortest path a → b through the allowed region: a visibility graph over
  the vertices of the zones inflated by a further ``node_clearance_m`` (and the reflex
  corners of the inclusion polygons, shrunk likewise) searched with Dijkstra. The extra
  clearance makes the next leg visible before the vehicle reaches a corner, so it turns
  the corner without stopping on it.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
TOL_M = 0.01  # points this close to an allowed boundary count as allowed
INCLUSION_CIRCLE_SIDES = 128
EXCLUSION_CIRCLE_SIDES = 16


@dataclass(frozen=True)
class Shape:
    """One fence item in NE metres: a polygon (``vertices_ne_m``, (k, 2)) or a circle."""

    inclusion: bool
    vertices_ne_m: tuple[tuple[float, float], ...] = ()
    centre_ne_m: tuple[float, float] | None = None
    radius_m: float = 0.0

    @property
    def is_circle(self) -> bool:
        return self.centre_ne_m is not None

    def contains(self, p_ne: Array) -> bool:
        """Whether the horizontal point lies inside the shape itself (no margin)."""
        p = np.asarray(p_ne, float)[:2]
        if self.centre_ne_m is not None:
            return math.hypot(p[0] - self.centre_ne_m[0], p[1] - self.centre_ne_m[1]) <= (
                self.radius_m
            )
        return bool(_inside(np.asarray(self.vertices_ne_m, float), p[None])[0])

    def breached(self, p_ne: Array) -> bool:
        """Outside an inclusion, or inside an exclusion (no margin)."""
        return self.contains(p_ne) != self.inclusion


def circle(centre_ne_m: Sequence[float], radius_m: float, inclusion: bool) -> Shape:
    """A circular fence item."""
    return Shape(inclusion, (), (float(centre_ne_m[0]), float(centre_ne_m[1])), float(radius_m))


def polygon(vertices_ne_m: Sequence[Sequence[float]], inclusion: bool) -> Shape:
    """A polygonal fence item (vertices in either order, not closed)."""
    v = tuple((float(a), float(b)) for a, b in vertices_ne_m)
    if len(v) < 3:
        raise ValueError("a fence polygon needs at least 3 vertices")
    if abs(_signed_area(np.asarray(v))) < 1e-6:
        raise ValueError("a fence polygon must enclose an area")
    return Shape(inclusion, v)


def _signed_area(v: Array) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _offset(v: Array, d: float) -> Array:
    """Polygon ``v`` with every edge moved ``d`` outward (negative: inward), miter corners."""
    if _signed_area(v) < 0:
        v = v[::-1]
    e = np.roll(v, -1, axis=0) - v  # edge i: v[i] → v[i+1], counter-clockwise
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)  # outward normal of a CCW polygon
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = v + d * n  # a point on each moved edge line
    out = np.empty_like(v)
    for i in range(len(v)):
        j = i - 1  # edges j and i meet at vertex i
        a = np.array([e[j], -e[i]]).T
        if abs(np.linalg.det(a)) < 1e-9:  # collinear edges: the vertex just moves
            out[i] = v[i] + d * n[i]
            continue
        s = np.linalg.solve(a, p[i] - p[j])
        out[i] = p[j] + s[0] * e[j]
    return out


def _regular(centre: Sequence[float], r: float, sides: int) -> Array:
    a = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    return np.stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)], axis=1)


def _inflate(s: Shape, d: float) -> Array:
    """The conservative polygon of ``s`` with the margin ``d`` applied (module docstring)."""
    if s.centre_ne_m is not None:
        if s.inclusion:
            r = s.radius_m - d
            if r <= 0:
                raise ValueError(f"fence circle of radius {s.radius_m} m is within the margin")
            return _regular(s.centre_ne_m, r, INCLUSION_CIRCLE_SIDES)
        n = EXCLUSION_CIRCLE_SIDES
        return _regular(s.centre_ne_m, (s.radius_m + d) / math.cos(math.pi / n), n)
    v = np.asarray(s.vertices_ne_m, float)
    if _signed_area(v) < 0:
        v = v[::-1]
    out = _offset(v, -d if s.inclusion else d)
    e_old = np.roll(v, -1, axis=0) - v
    e_new = np.roll(out, -1, axis=0) - out
    flipped = np.any(np.sum(e_old * e_new, axis=1) <= 0)  # an edge shrank through zero
    if d > 0 and (flipped or _signed_area(out) <= 0 or not _simple(out)):
        raise ValueError(
            f"fence polygon {s.vertices_ne_m[:3]}… is too narrow for a margin of {d} m"
        )
    return out


def _simple(v: Array) -> bool:
    """Whether the closed polygon ``v`` has no two non-adjacent edges crossing."""
    k = len(v)
    a, b = v, np.roll(v, -1, axis=0)
    for i in range(k):
        t, u = _crossings(a[i], b[i], a, b)
        hit = (t > 1e-9) & (t < 1 - 1e-9) & (u > 1e-9) & (u < 1 - 1e-9)
        hit[[i, (i - 1) % k, (i + 1) % k]] = False
        if hit.any():
            return False
    return True


def _inside(v: Array, pts: Array) -> NDArray[np.bool_]:
    """Even-odd point-in-polygon for many points (m, 2) against polygon ``v`` (k, 2)."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    x1, y1 = v[:, 0][None], v[:, 1][None]
    x2, y2 = np.roll(v[:, 0], -1)[None], np.roll(v[:, 1], -1)[None]
    straddle = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return np.asarray(np.count_nonzero(straddle & (x < xc), axis=1) % 2 == 1)


def _edge_dist(v: Array, pts: Array) -> Array:
    """Distance (m) of each point (m, 2) to the boundary of polygon ``v``."""
    a, b = v[None], np.roll(v, -1, axis=0)[None]
    ab = b - a
    ap = pts[:, None, :] - a
    t = np.clip(np.sum(ap * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-12), 0.0, 1.0)
    d = ap - t[..., None] * ab
    return np.asarray(np.sqrt(np.min(np.sum(d * d, axis=2), axis=1)))


def _crossings(p: Array, q: Array, a: Array, b: Array) -> tuple[Array, Array]:
    """Parameters (t along p→q, u along each a→b) where the lines cross (NaN if parallel)."""
    r = q - p
    s = b - a
    den = r[0] * s[:, 1] - r[1] * s[:, 0]
    ap = a - p
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (ap[:, 0] * s[:, 1] - ap[:, 1] * s[:, 0]) / den
        u = (ap[:, 0] * r[1] - ap[:, 1] * r[0]) / den
    bad = np.abs(den) < 1e-12
    t[bad] = np.nan
    u[bad] = np.nan
    return t, u


class Geofence:
    """The allowed horizontal region: inside every inclusion, outside every exclusion.

    Parameters
    ----------
    shapes : sequence of Shape
        Inclusions and exclusions, NE metres about home.
    margin_m : float
        Stay this far inside every inclusion and outside every exclusion.
    node_clearance_m : float
        Detour corners are this much further out than the margin.
    """

    def __init__(
        self, shapes: Sequence[Shape], margin_m: float, node_clearance_m: float = 1.0
    ) -> None:
        self.shapes = tuple(shapes)
        self.margin_m = float(margin_m)
        self.polys = [_inflate(s, self.margin_m) for s in self.shapes]
        self.incl = [s.inclusion for s in self.shapes]
        if self.polys:
            self._a = np.concatenate(self.polys)
            self._b = np.concatenate([np.roll(p, -1, axis=0) for p in self.polys])
        else:
            self._a = self._b = np.zeros((0, 2))
        self._corners = self._static_corners()
        if self.polys and len(self._corners) == 0:
            raise ValueError("the fence and its margin leave no room to fly")
        nodes = []
        for s, poly in zip(self.shapes, self.polys, strict=True):
            wide = _inflate(s, self.margin_m + node_clearance_m)
            if s.inclusion:  # only reflex corners of an inclusion bend a shortest path
                wide = wide[_reflex(poly)]
            nodes.extend(wide)
        cand = np.asarray(nodes, float).reshape(-1, 2)
        self.nodes = cand[self.allowed_many(cand)] if len(cand) else cand
        n = len(self.nodes)
        self._vis = np.zeros((n, n), bool)
        for i in range(n):
            for j in range(i + 1, n):
                self._vis[i, j] = self._vis[j, i] = self.segment_clear(self.nodes[i], self.nodes[j])

    # ----------------------------------------------------------- predicates
    def allowed_many(self, pts: Array, tol_m: float = TOL_M) -> NDArray[np.bool_]:
        """Whether each point (m, 2) is allowed (within ``tol_m`` of it)."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        ok = np.ones(len(pts), bool)
        for poly, inc in zip(self.polys, self.incl, strict=True):
            inside = _inside(poly, pts)
            good = inside if inc else ~inside
            bad = ~good
            if bad.any():
                near = _edge_dist(poly, pts[bad]) <= tol_m
                good[np.flatnonzero(bad)[near]] = True
            ok &= good
        return ok

    def allowed(self, p_ne: Array, tol_m: float = TOL_M) -> bool:
        """Whether the horizontal point is inside the fence minus its margin."""
        p = np.asarray(p_ne, float)[:2]
        return bool(np.all(np.isfinite(p))) and bool(self.allowed_many(p[None], tol_m)[0])

    def breached(self, p_ne: Array) -> bool:
        """Whether the point is outside the fence itself (no margin): for scoring."""
        return any(s.breached(p_ne) for s in self.shapes)

    def segment_clear(self, a: Array, b: Array) -> bool:
        """Whether the straight path a → b (NE m) stays allowed all along."""
        a = np.asarray(a, float)[:2]
        b = np.asarray(b, float)[:2]
        if not self.polys:
            return True
        if not (self.allowed(a) and self.allowed(b)):
            return False
        if float(np.hypot(*(b - a))) < 1e-9:
            return True
        t, u = _crossings(a, b, self._a, self._b)
        hit = (t > 0) & (t < 1) & (u >= -1e-9) & (u <= 1 + 1e-9)
        cuts = np.unique(np.concatenate([[0.0, 1.0], t[hit]]))
        mids = 0.5 * (cuts[:-1] + cuts[1:])
        pts = a[None] + mids[:, None] * (b - a)[None]
        return bool(np.all(self.allowed_many(pts)))

    # ---------------------------------------------------------------- clamp
    def _static_corners(self) -> Array:
        """Allowed vertices and edge crossings: the corners of the allowed region."""
        if not self.polys:
            return np.zeros((0, 2))
        pts = [self._a]
        for i in range(len(self.polys)):
            for j in range(i + 1, len(self.polys)):
                pi, pj = self.polys[i], self.polys[j]
                for k in range(len(pi)):
                    t, u = _crossings(
                        pi[k], np.roll(pi, -1, axis=0)[k], pj, np.roll(pj, -1, axis=0)
                    )
                    ok = (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
                    if ok.any():
                        pts.append(pi[k][None] + t[ok][:, None] * (pi[(k + 1) % len(pi)] - pi[k]))
        c = np.concatenate(pts)
        return c[self.allowed_many(c)]

    def clamp(self, p_ne: Array) -> Array:
        """The nearest allowed horizontal point to ``p_ne`` (itself when allowed)."""
        p = np.asarray(p_ne, float)[:2]
        if not self.polys or self.allowed(p):
            return p.copy()
        ab = self._b - self._a
        t = np.clip(
            np.sum((p - self._a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-12),
            0.0,
            1.0,
        )
        proj = self._a + t[:, None] * ab
        proj = proj[self.allowed_many(proj)]
        cand = np.concatenate([proj, self._corners])
        return np.asarray(cand[int(np.argmin(np.sum((cand - p) ** 2, axis=1)))], float).copy()

    # ---------------------------------------------------------------- detour
    def path(self, a: Array, b: Array) -> list[Array] | None:
        """Shortest allowed path a → b as its waypoints after ``a`` (``[b]`` when the
        straight path is clear); None when ``b`` cannot be reached. ``a`` and ``b`` must
        be allowed (clamp them first)."""
        a = np.asarray(a, float)[:2]
        b = np.asarray(b, float)[:2]
        if self.segment_clear(a, b):
            return [b]
        n = len(self.nodes)
        if n == 0:
            return None
        va = np.array([self.segment_clear(a, q) for q in self.nodes])
        vb = np.array([self.segment_clear(q, b) for q in self.nodes])
        dist = np.full(n, math.inf)
        prev = np.full(n, -1)
        heap: list[tuple[float, int]] = []
        for i in np.flatnonzero(va):
            dist[i] = float(np.hypot(*(self.nodes[i] - a)))
            heapq.heappush(heap, (dist[i], int(i)))
        best, best_i = math.inf, -1
        while heap:
            d, i = heapq.heappop(heap)
            if d > dist[i] or d >= best:
                continue
            if vb[i]:
                total = d + float(np.hypot(*(b - self.nodes[i])))
                if total < best:
                    best, best_i = total, i
            for j in np.flatnonzero(self._vis[i]):
                nd = d + float(np.hypot(*(self.nodes[j] - self.nodes[i])))
                if nd < dist[j]:
                    dist[j], prev[j] = nd, i
                    heapq.heappush(heap, (nd, int(j)))
        if best_i < 0:
            return None
        out = [b]
        i = best_i
        while i >= 0:
            out.append(self.nodes[i].copy())
            i = int(prev[i])
        return out[::-1]

    def contains_region_of(self, other: Geofence) -> str:
        """'' when the boundary of ``other``'s allowed region (its corners and a point
        every 2 m along its edges) is inside this fence (no margin); else why not. (A
        zone of this fence lying wholly inside ``other``'s region is not seen here: the
        caller checks the zones' own points.)"""
        pts = other.sample_points()
        for p in pts:
            if self.breached(p):
                return f"point ({p[0]:.1f}, {p[1]:.1f}) m N/E of home is outside it"
        return ""

    def sample_points(self, step_m: float = 2.0) -> Array:
        """Points covering the allowed region's boundary (every ``step_m``) and corners."""
        if not self.polys:
            return np.zeros((0, 2))
        ab = self._b - self._a
        lens = np.hypot(ab[:, 0], ab[:, 1])
        pts = [self._corners]
        for a, d, ln in zip(self._a, ab, lens, strict=True):
            k = max(2, int(ln / step_m) + 1)
            pts.append(a[None] + np.linspace(0.0, 1.0, k)[:, None] * d[None])
        c = np.concatenate(pts)
        return c[self.allowed_many(c)]


def _reflex(v: Array) -> NDArray[np.bool_]:
    """Which vertices of polygon ``v`` are reflex (interior angle > 180°)."""
    if _signed_area(v) < 0:
        v = v[::-1]
        flip = True
    else:
        flip = False
    e_in = v - np.roll(v, 1, axis=0)
    e_out = np.roll(v, -1, axis=0) - v
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    r = cross < -1e-9
    return r[::-1] if flip else r
