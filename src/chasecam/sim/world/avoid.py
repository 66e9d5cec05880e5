"""Personal space: modelled pedestrians steer around predicted collisions (a velocity obstacle).

A walker, runner or crosser with ``personal_radius_m`` R > 0 looks ``avoid_horizon_s`` T
ahead. Every other present actor j is to be kept d_j = R + e_j away, centre to centre,
where e_j is how far j's body reaches beyond half a person's width (0 for a person, about
1.25 m for a car); j is assumed to move on at its velocity of the start of the step.

A candidate (heading, speed) is followed the way the actor would follow it: turning at
its turn rate, speeding up or braking within its limits (:func:`first_collisions`,
sampled every ``STEP_S``). It collides when it first comes nearer than d_j to some j
while closing in (so one already too close may walk away, never further in).

When the velocity the motion model wants (its target heading at its cruise speed) has
no collision within T, nothing changes; a cheap screen decides most steps
(:func:`steer`: straight-line times to collision, :func:`straight_collision_s`).
Otherwise the pedestrian picks, from headings all round in 7.5° steps and speeds of ¼,
½, ¾ and 1 × cruise (and standing still), the collision-free candidate nearest the
wanted velocity, a slowed one costing a little more than a turned one, passing on the
right when left and right cost the same; when every candidate collides within T, the one
whose collision is latest. The choice is a target heading and speed for this step only:
the turn-rate and accel/brake limits still apply, and the motion model's own target is
untouched. Every neighbour is assumed to keep its velocity (it may dodge too: both then
take the full share, and pass a little wider), so a recorded, static or road actor,
which does not yield, is avoided all the same. Deterministic and draw-free.

All actors decide from a :class:`Crowd` taken before any of them moves in the step, so
the order in which the world steps them does not matter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PERSON_HALF_M = 0.25  # half a person's shoulder width (ActorConfig.width_m default 0.5 m)
_HEADINGS_RAD = np.radians(np.arange(-180.0, 180.0, 7.5))  # offsets from the wanted heading
_SPEEDS = np.array([1.0, 0.75, 0.5, 0.25])  # × cruise
_SLOW_COST = 0.5  # extra cost per unit of speed given up (people turn before they stop)
_RIGHT_BIAS = 1e-3  # left costs this much more: pass on the right when it is a tie
STEP_S = 0.05  # the predicted paths are sampled this often, s
_STRAIGHT_RAD = math.radians(5.0)  # a smaller turn still to make counts as straight on
_BATCH = 24  # candidates tried at a time


@dataclass(frozen=True)
class Crowd:
    """Every present actor at the start of a world step, N entries each, in world order.

    Attributes
    ----------
    ids : tuple of int
        Actor ids.
    pos_ne_m : tuple of (float, float)
        Positions (north, east), m.
    vel_ne_m_s : tuple of (float, float)
        Velocities over the last step (north, east), m/s.
    extra_m : tuple of float
        How much more than half a person's width the actor's body reaches, m (≥ 0).
    crossing : tuple of bool
        A crosser on its way across the subject's path: it keeps its drawn miss from the
        subject, so the subject leaves that spacing to it.
    """

    ids: tuple[int, ...]
    pos_ne_m: tuple[tuple[float, float], ...]
    vel_ne_m_s: tuple[tuple[float, float], ...]
    extra_m: tuple[float, ...]
    crossing: tuple[bool, ...]


@dataclass(frozen=True)
class Mover:
    """A pedestrian about to step: where it heads, what it wants and what it can do.

    Headings are radians from north toward east; speeds m/s.
    """

    heading_rad: float
    speed_m_s: float
    want_heading_rad: float  # the motion model's target heading
    cruise_m_s: float  # and speed
    turn_rate_rad_s: float
    accel_m_s2: float
    brake_m_s2: float
    horizon_s: float


def first_collisions(
    me: Mover,
    target_heading_rad: NDArray[np.float64],
    target_speed_m_s: NDArray[np.float64],
    rel_pos_m: NDArray[np.float64],
    vel_ne_m_s: NDArray[np.float64],
    keep_m: NDArray[np.float64],
) -> NDArray[np.float64]:
    """When each candidate first closes in on a neighbour nearer than ``keep_m``, s (inf: never).

    The own path turns at the turn rate toward the candidate's heading and speeds up or
    brakes toward its speed, sampled every ``STEP_S`` over the horizon; each neighbour
    moves on at its velocity. A collision is a sample nearer than ``keep_m`` that is
    nearer than the one before (so a pedestrian already too close may still walk away).

    Parameters
    ----------
    me : Mover
        Own state and limits.
    target_heading_rad, target_speed_m_s : ndarray, shape (M,)
        The candidates.
    rel_pos_m : ndarray, shape (K, 2)
        Neighbours' positions minus own, (north, east) m.
    vel_ne_m_s : ndarray, shape (K, 2)
        Neighbours' velocities, m/s.
    keep_m : ndarray, shape (K,)
        Distance to keep from each, centre to centre, m.

    Returns
    -------
    ndarray, shape (M,)
    """
    t = STEP_S * np.arange(1, max(1, math.ceil(me.horizon_s / STEP_S)) + 1)  # (n,)
    mid = t - 0.5 * STEP_S
    err = (target_heading_rad - me.heading_rad + math.pi) % (2 * math.pi) - math.pi
    h = me.heading_rad + np.sign(err)[:, None] * np.minimum(
        np.abs(err)[:, None], me.turn_rate_rad_s * mid
    )  # (M, n)
    dv = target_speed_m_s[:, None] - me.speed_m_s
    v = np.maximum(0.0, me.speed_m_s + np.clip(dv, -me.brake_m_s2 * mid, me.accel_m_s2 * mid))
    own = np.cumsum(STEP_S * v[..., None] * np.stack([np.cos(h), np.sin(h)], axis=-1), axis=1)
    other = rel_pos_m[None] + t[:, None, None] * vel_ne_m_s[None]  # (n, K, 2)
    gap = other[None] - own[:, :, None, :]
    d2 = np.einsum("mnki,mnki->mnk", gap, gap)  # squared distances, (M, n, K)
    start = np.einsum("ki,ki->k", rel_pos_m, rel_pos_m)
    before = np.concatenate([np.broadcast_to(start, (len(d2), 1, len(keep_m))), d2[:, :-1]], axis=1)
    hit = ((d2 < keep_m**2) & (d2 < before)).any(axis=2)  # (M, n)
    first = np.argmax(hit, axis=1)
    return np.where(hit.any(axis=1), t[first], np.inf)


def straight_collision_s(p_n: float, p_e: float, w_n: float, w_e: float, keep: float) -> float:
    """When a straight relative motion first comes within ``keep``, s (inf: never).

    ``p`` is the neighbour's position minus one's own (m), ``w`` one's velocity minus the
    neighbour's (m/s): the first t ≥ 0 with |p − w t| = keep, (b − √(b² − a c)) / a with
    a = |w|², b = p·w, c = |p|² − keep²; 0 when already within ``keep`` and closing in.
    """
    b = p_n * w_n + p_e * w_e
    if b <= 0.0:  # not closing in
        return math.inf
    c = p_n * p_n + p_e * p_e - keep * keep
    if c < 0.0:
        return 0.0
    a = w_n * w_n + w_e * w_e
    disc = b * b - a * c
    return math.inf if disc < 0.0 else (b - math.sqrt(disc)) / a


def steer(
    me: Mover, neighbours: list[tuple[float, float, float, float, float]]
) -> tuple[float, float] | None:
    """The heading (rad) and speed (m/s) to aim for this step, or None if the way is clear.

    Parameters
    ----------
    me : Mover
        Own state, wish and limits.
    neighbours : list of (p_n, p_e, v_n, v_e, keep)
        Each neighbour's position minus one's own (m), its velocity (m/s) and the
        distance to keep from it, centre to centre (m).

    Notes
    -----
    A cheap screen comes first (most steps of a crowd have no one in the way): a neighbour
    too far to meet within the horizon is left out, and when neither the present velocity
    nor the wanted one, each held straight, meets anyone within the horizon and the turn
    still to make is under ``_STRAIGHT_RAD``, the way is clear. Otherwise the turning
    paths of :func:`first_collisions` decide.
    """
    horizon = me.horizon_s
    fastest = max(me.cruise_m_s, me.speed_m_s)
    want_n = me.cruise_m_s * math.cos(me.want_heading_rad)
    want_e = me.cruise_m_s * math.sin(me.want_heading_rad)
    now_n, now_e = me.speed_m_s * math.cos(me.heading_rad), me.speed_m_s * math.sin(me.heading_rad)
    near = []
    risky = False
    for p_n, p_e, v_n, v_e, keep in neighbours:
        if math.hypot(p_n, p_e) - keep > (fastest + math.hypot(v_n, v_e)) * horizon:
            continue
        near.append((p_n, p_e, v_n, v_e, keep))
        risky = risky or (
            straight_collision_s(p_n, p_e, want_n - v_n, want_e - v_e, keep) <= horizon
            or straight_collision_s(p_n, p_e, now_n - v_n, now_e - v_e, keep) <= horizon
        )
    turn = abs((me.want_heading_rad - me.heading_rad + math.pi) % (2 * math.pi) - math.pi)
    if not near or (not risky and turn <= _STRAIGHT_RAD):
        return None
    arr = np.array(near)
    return _choose(me, arr[:, :2], arr[:, 2:4], arr[:, 4])


def _choose(
    me: Mover,
    rel_pos_m: NDArray[np.float64],
    vel_ne_m_s: NDArray[np.float64],
    keep_m: NDArray[np.float64],
) -> tuple[float, float] | None:
    """:func:`steer` once the screen has let a neighbour through (shapes (K, 2), (K,)).

    The candidates are tried cheapest first, a batch at a time; the first (the wanted
    velocity itself) free of collisions means the way is clear after all.
    """
    h = me.want_heading_rad + _CAND_OFFS
    speed = _CAND_FRAC * me.cruise_m_s
    t = np.full(len(h), np.inf)
    for lo in range(0, len(h), _BATCH):
        sl = slice(lo, lo + _BATCH)
        t[sl] = first_collisions(me, h[sl], speed[sl], rel_pos_m, vel_ne_m_s, keep_m)
        free = np.flatnonzero(t[sl] > me.horizon_s)
        if len(free):
            k = lo + int(free[0])
            break
    else:  # no way out within the horizon: put the collision off as long as possible
        k = int(np.argmin(_CAND_COST + me.horizon_s / t))
    if k == 0:
        return None
    return (float(h[k]) if _CAND_FRAC[k] > 0.0 else me.heading_rad), float(speed[k])


def _candidates() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Heading offsets (rad), speed fractions and costs of the candidates, cheapest first.

    The cost is the distance from the wanted velocity in units of the cruise speed, plus
    ``_SLOW_COST`` per unit of speed given up and ``_RIGHT_BIAS`` for a turn to the left;
    the wanted velocity itself (offset 0, full speed) comes first.
    """
    frac = np.append(np.repeat(_SPEEDS, len(_HEADINGS_RAD)), 0.0)
    offs = np.append(np.tile(_HEADINGS_RAD, len(_SPEEDS)), 0.0)
    gap = np.hypot(frac * np.cos(offs) - 1.0, frac * np.sin(offs))
    cost = gap + _SLOW_COST * (1.0 - frac) + _RIGHT_BIAS * (offs < 0.0)
    order = np.argsort(cost, kind="stable")
    return offs[order], frac[order], cost[order]


_CAND_OFFS, _CAND_FRAC, _CAND_COST = _candidates()
