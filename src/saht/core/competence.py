"""Competence of an episode for its goal (docs/algorithms.md §3)."""

from __future__ import annotations

import math

import numpy as np

from saht.core.spaces import Box

__all__ = ["competence", "cost_weighted_distance"]


def cost_weighted_distance(distance: float, length: int, gamma: float) -> float:
    """d·γ^(n−1): the distance of an n-primitive policy's outcome, penalised for its length."""
    return distance * gamma ** (length - 1) if gamma != 1.0 else distance


def competence(
    space: Box, goal: np.ndarray, reached: np.ndarray | None, length: int = 1, gamma: float = 1.0
) -> float:
    """competence(ω_g, ω) = max(0, 1 − d·γ^(n−1)), d the normalised distance / √dim; 0 if absent.

    Args:
        space: the goal's outcome subspace Ω_i.
        goal: the goal outcome ω_g (raw units).
        reached: the outcome reached in Ω_i, or None when it did not happen.
        length: n, the length of the executed policy.
        gamma: γ, the length cost (1.2 for the SGIM-PB family, 1 otherwise).
    """
    if reached is None:
        return 0.0
    d = _point_distance(space, goal, reached)
    return max(0.0, 1.0 - cost_weighted_distance(d, length, gamma)) if math.isfinite(d) else 0.0


def _point_distance(space: Box, a: np.ndarray, b: np.ndarray) -> float:
    """``float(space.distance(a, b))``: for two float64 points of fewer than 8 dimensions in
    Python floats (the same operations: numpy sums fewer than 8 squares one after another
    from 0), else through numpy."""
    ranges = space._range.tolist()
    if (
        type(a) is np.ndarray
        and type(b) is np.ndarray
        and a.dtype == np.float64
        and b.dtype == np.float64
        and a.shape == b.shape == (len(ranges),)
        and len(ranges) < 8
        and min(ranges) > 0.0
    ):
        total = 0.0
        for x, y, r in zip(a.tolist(), b.tolist(), ranges, strict=True):
            diff = (x - y) / r
            total += diff * diff
        return math.sqrt(total) / space._sqrt_dim
    return float(space.distance(a, b))
