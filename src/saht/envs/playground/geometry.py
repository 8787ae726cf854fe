"""Geometry of ``playground``: the arena, its walls, the bodies' sizes and straight drives.

Pure functions of positions (no physics), shared by the world (:mod:`.world`) and its solver
(:mod:`.solver`). The arena's free area is [−1, 1]² inside the outer walls; the inner wall is a
capsule around the segment ``INNER_WALL``. A primitive turns the robot by at most
``MAX_ROTATION`` and drives it at most ``MAX_TRANSLATION``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "ARENA_HALF_WIDTH",
    "INNER_WALL",
    "MAX_ROTATION",
    "MAX_TRANSLATION",
    "OBJECT_RADIUS",
    "PRIMITIVE_DURATION",
    "ROBOT_RADIUS",
    "SPOT_RADIUS",
    "WALL_THICKNESS",
    "circle_waypoints",
    "drive_policy",
    "is_free",
    "segment_blocked",
    "segment_distance",
    "wrap_angle",
]

ARENA_HALF_WIDTH = 1.0
"""The arena's free area is [−1, 1]²: the walls' inner faces lie at ±1."""
WALL_THICKNESS = 0.05
"""Thickness of the outer walls and of the inner wall."""
INNER_WALL = ((0.0, -0.5), (0.0, 0.5))
"""Axis of the inner wall: a capsule of radius WALL_THICKNESS/2 around this segment."""
ROBOT_RADIUS = 0.05
OBJECT_RADIUS = 0.05
SPOT_RADIUS = 0.08
MAX_ROTATION = math.pi / 2
"""Rotation of a primitive with w_r = ±1 (radians)."""
MAX_TRANSLATION = 0.3
"""Distance driven by a primitive with w_t = ±1 (when nothing is in the way)."""
PRIMITIVE_DURATION = 1.0
"""Simulated seconds one primitive's translation lasts."""


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to [−π, π)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.hypot(*(a + t * ab - p)))


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    def orient(p, q, r) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    d1, d2 = orient(c, d, a), orient(c, d, b)
    d3, d4 = orient(a, b, c), orient(a, b, d)
    return d1 * d2 < 0 and d3 * d4 < 0


def segment_distance(a: Sequence[float], b: Sequence[float], c: Sequence[float], d: Sequence[float]) -> float:
    """Euclidean distance between the segments [a, b] and [c, d] (0 if they cross)."""
    a, b, c, d = (np.asarray(v, dtype=float) for v in (a, b, c, d))
    if _segments_cross(a, b, c, d):
        return 0.0
    return min(
        _point_segment_distance(a, c, d),
        _point_segment_distance(b, c, d),
        _point_segment_distance(c, a, b),
        _point_segment_distance(d, a, b),
    )


def drive_policy(
    position: Sequence[float], heading: float, target: Sequence[float]
) -> tuple[np.ndarray, float]:
    """A complex policy driving the robot straight from ``position`` to ``target``.

    The first primitive turns towards the target (or away from it, to drive backwards, when that
    turn is smaller) and every primitive drives an equal share of the distance, at most
    MAX_TRANSLATION each. Obstacles are ignored.

    Returns:
        ``(policy, heading)``: the ``(n, 2)`` primitives (n = 0 if already there) and the robot's
        heading after them.
    """
    delta = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    distance = float(np.hypot(*delta))
    if distance < 1e-12:
        return np.zeros((0, 2)), heading
    turn = wrap_angle(math.atan2(delta[1], delta[0]) - heading)
    sign = 1.0
    if abs(turn) > MAX_ROTATION:
        turn, sign = wrap_angle(turn - math.pi), -1.0
    n = math.ceil(distance / MAX_TRANSLATION - 1e-9)
    policy = np.zeros((n, 2))
    policy[0, 0] = turn / MAX_ROTATION
    policy[:, 1] = sign * distance / n / MAX_TRANSLATION
    return policy, wrap_angle(heading + turn)


def circle_waypoints(
    start: np.ndarray, centre: np.ndarray, direction: np.ndarray, radius: float
) -> list[np.ndarray]:
    """Points around a circle (chords of ≤ 45°) from ``start``'s side to the ``direction`` side."""
    begin = math.atan2(*(start - centre)[::-1])
    end = math.atan2(direction[1], direction[0])
    sweep = wrap_angle(end - begin)
    n = max(1, math.ceil(abs(sweep) / (math.pi / 4)))
    angles = begin + sweep * np.arange(n + 1) / n
    return [centre + radius * np.array([math.cos(a), math.sin(a)]) for a in angles]


_INNER_WALL_ARRAYS = tuple(np.array(p, dtype=float) for p in INNER_WALL)


def is_free(point: Sequence[float], radius: float = ROBOT_RADIUS, margin: float = 0.0) -> bool:
    """Whether a disc of ``radius`` centred at ``point`` fits between the walls (+ margin)."""
    x, y = float(point[0]), float(point[1])
    limit = ARENA_HALF_WIDTH - radius - margin
    if not (abs(x) <= limit and abs(y) <= limit):
        return False
    wall_distance = _point_segment_distance(np.array([x, y]), *_INNER_WALL_ARRAYS)
    return wall_distance >= WALL_THICKNESS / 2 + radius + margin


def segment_blocked(a: Sequence[float], b: Sequence[float], radius: float = ROBOT_RADIUS) -> bool:
    """Whether a disc of ``radius`` moving straight from ``a`` to ``b`` hits a wall.

    Purely geometric (no physics, objects ignored): the move is blocked when its end points
    leave the arena's free square or the segment passes within ``radius`` of the inner wall.
    """
    if not (_in_square(a, radius) and _in_square(b, radius)):
        return True
    clearance = segment_distance(a, b, *INNER_WALL)
    return clearance < WALL_THICKNESS / 2 + radius


def _in_square(point: Sequence[float], radius: float) -> bool:
    limit = ARENA_HALF_WIDTH - radius
    return abs(float(point[0])) <= limit and abs(float(point[1])) <= limit
