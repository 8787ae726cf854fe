"""Reference implementations of the memory's nearest-neighbour rules, in plain numpy.

The rules (docs/design.md, "Memory") say what the k nearest neighbours of a query are without
reference to any search structure; :mod:`saht.core.memory_grid` computes them fast and the property
tests check it against these functions, which compute them in the most direct way:

- the squared distance of a point to a query is summed over dimensions in their order,
  ``((x0 − q0)² + (x1 − q1)²) + ...``, in float64 (one order whatever the dimension or the CPU);
- the k nearest are the first k points ordered by (squared distance, insertion index): of several
  points tied with the k-th, the lowest insertion indices are returned;
- the distances returned are the square roots of those squared distances.
"""

from __future__ import annotations

import numpy as np

__all__ = ["contextual_best_point", "nearest", "nearest_batch", "squared_distances"]


def squared_distances(points: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Squared distances of every row of ``points`` to ``q``, summed over dimensions in order."""
    points = np.asarray(points, dtype=float)
    q = np.asarray(q, dtype=float)
    d2 = np.zeros(len(points))
    for j in range(points.shape[1]):
        diff = points[:, j] - q[j]
        d2 = d2 + diff * diff
    return d2


def nearest(points: np.ndarray, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``min(k, len(points))`` nearest rows of ``points`` to ``q``: (distances, indices),
    ordered by (squared distance, index)."""
    d2 = squared_distances(points, q)
    order = np.lexsort((np.arange(len(d2)), d2))[:k]
    return np.sqrt(d2[order]), order.astype(np.intp)


def nearest_batch(points: np.ndarray, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest` of every row of ``queries``: ``(m, min(k, len(points)))`` arrays."""
    k = min(k, len(points))
    found = [nearest(points, q, k) for q in np.asarray(queries, dtype=float)]
    dist = np.array([d for d, _ in found]).reshape(len(found), k)
    idx = np.array([i for _, i in found], dtype=np.intp).reshape(len(found), k)
    return dist, idx


def contextual_best_point(
    outcomes: np.ndarray,
    contexts: np.ndarray,
    lengths: np.ndarray,
    boxes: tuple,
    goal: np.ndarray,
    context: np.ndarray,
    weight: float,
    gamma: float = 1.0,
    k: int = 10,
    max_length: int | None = None,
    frame=None,
) -> tuple[int, float] | None:
    """The contextual memory's inverse look-up by brute force (docs/design.md, "Contextual memory").

    Args:
        outcomes: ``(n, d_ω)`` raw outcomes of one subspace, in insertion order.
        contexts: ``(n, d_c)`` the start context of each outcome's episode.
        lengths: ``(n,)`` the length of each outcome's prefix.
        boxes: ``(outcome low, outcome high, context low, context high)``.
        goal, context: the query (raw).
        weight: w, the context's weight.
        gamma, k, max_length: the cost-weighted choice, as :meth:`EpisodicMemory.choose_point`.
        frame: ``(relative low, relative high, f)`` for a subspace looked up relative to its
            start context: outcomes and goal are mapped by ``f(outcome, context)`` one at a time
            and normalised in the relative box (None: as they are).

    Returns:
        (index of the chosen outcome, its cost-weighted joint distance), or None when empty.
    """
    if len(outcomes) == 0:
        return None
    low, high, context_low, context_high = (np.asarray(b, dtype=float) for b in boxes)
    d_outcome, d_context = outcomes.shape[1], contexts.shape[1]
    if frame is not None:
        low, high, to_frame = np.asarray(frame[0], dtype=float), np.asarray(frame[1], dtype=float), frame[2]
        outcomes = np.array([to_frame(o, c) for o, c in zip(outcomes, contexts, strict=True)], dtype=float)
        goal = to_frame(np.asarray(goal, dtype=float), np.asarray(context, dtype=float))

    def joint(points: np.ndarray, starts: np.ndarray) -> np.ndarray:
        part = (points - low) / (high - low) / np.sqrt(d_outcome)
        context_part = (weight / np.sqrt(d_context)) * ((starts - context_low) / (context_high - context_low))
        return np.concatenate([part, context_part], axis=-1)

    stored = joint(np.asarray(outcomes, dtype=float), np.asarray(contexts, dtype=float))
    query = joint(np.asarray(goal, dtype=float)[None, :], np.asarray(context, dtype=float)[None, :])[0]
    narrow = gamma == 1.0 and max_length is None
    dist, idx = nearest(stored, query, 1 if narrow else k)
    weighted = dist * gamma ** np.asarray(lengths)[idx] if gamma != 1.0 else dist.copy()
    if max_length is not None and np.any(np.asarray(lengths)[idx] <= max_length):
        weighted[np.asarray(lengths)[idx] > max_length] = np.inf
    best = int(np.argmin(weighted))
    return int(idx[best]), float(weighted[best])
