"""The models' k-NN index: a compiled k-d tree for inputs of 3 or more dimensions.

A model's inputs z = (x, c) and its (y, c) keys have 4 or more dimensions on the playground; the
memory's grid (:class:`~saht.core.memory_index.NearestNeighbourIndex`) cuts cells on the first
two only, so a query there scans many points. :class:`ModelIndex` answers exactly as that index
does (the ``k`` points of least squared distance summed over dimensions in their order, ties by
insertion index, the same points, distances and rebuild schedule, so the same saved state) from
a k-d tree over its older points and a scan of the newer ones. A box of the tree is passed over
only when it lies strictly beyond the k-th best found (with the grid's margin for rounding), so
no tied point is missed; which points are returned never depends on the tree's shape.

The tree is rebuilt when the points not in it pass an eighth of those in it (at least
``_MIN_SCAN``): a geometric schedule, about nine builds' worth of work in all.
"""

from __future__ import annotations

import numpy as np

import math

from saht.core._numeric import compiled
from saht.core.memory_grid import _insert
from saht.core.memory_index import NearestNeighbourIndex
from saht.learners.models.fit_kernels import _fit_neighbourhoods

__all__ = ["ModelIndex", "load_compiled"]

#: Points per leaf box of the tree.
_LEAF = 16

#: The tree is rebuilt once this many points (or an eighth of the tree's) are outside it.
_MIN_SCAN = 256

#: A box is passed over only when this fraction of its distance bound is beyond the k-th best.
_BOUND_MARGIN = 1.0 - 1e-6

#: From this dimension on the k-d tree answers (below, the grid cuts on every coordinate).
TREE_DIM = 3


class ModelIndex(NearestNeighbourIndex):
    """:class:`~saht.core.memory_index.NearestNeighbourIndex` whose searches (of 3 or more
    dimensions) run in a k-d tree: the same answers, the same state (see the module docstring)."""

    def __init__(self, dim: int, min_buffer: int = 256, max_buffer: int = 8192, rebuild_factor: float = 4.0):
        super().__init__(dim, min_buffer, max_buffer, rebuild_factor)
        self._tree: tuple | None = None
        self._tree_n = 0

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state` (the tree is built again on the first query)."""
        super().load_state(state)
        self._tree, self._tree_n = None, 0

    def query_batch(self, queries: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each query row: ``(distances, indices)``, both ``(m, k')``
        with k' = min(k, len(self)), by (distance, insertion index)."""
        if self.dim < TREE_DIM or not self._finite:
            return super().query_batch(queries, k)
        q = np.ascontiguousarray(queries, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        n, m = self._points._n, len(q)
        k = min(k, n)
        if k <= 0 or not _isfinite(q).all():
            return super().query_batch(q, k)
        tree = self._current_tree(n)
        dist = np.empty((m, k))
        idx = np.empty((m, k), dtype=np.int64)
        _tree_query_batch(q, k, *tree, self._points._data[self._tree_n : n], self._tree_n, dist, idx)
        return np.sqrt(dist), idx

    def query_fit(
        self,
        queries: np.ndarray,
        k: int,
        exclude_self: bool,
        outputs: np.ndarray,
        ridge: float,
        residual: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """:meth:`query_batch` and :func:`~saht.learners.models.fit_kernels.fit_neighbourhoods` of
        the neighbours (without the first when ``exclude_self`` and more than one) in one
        compiled call: ``(distance to the farthest neighbour, intercept, slope, residual)``, the
        same numbers as the two calls; None where the tree does not answer (fewer than 3
        dimensions, a non-finite point or query, an empty index): make the two calls then."""
        n = self._points._n
        k = min(k, n)
        if self.dim < TREE_DIM or not self._finite or k <= 0:
            return None
        q = np.ascontiguousarray(queries, dtype=float)
        if q.ndim != 2 or not _isfinite(q).all():
            return None
        tree = self._current_tree(n)
        skip = 1 if exclude_self and k > 1 else 0
        buffer = self._points._data[self._tree_n : n]
        return _tree_query_fit(
            q,
            k,
            skip,
            *tree,
            buffer,
            self._tree_n,
            self._points._data[:n],
            outputs,
            float(ridge),
            bool(residual),
        )

    def _current_tree(self, n: int) -> tuple:
        if self._tree is None or n - self._tree_n > max(_MIN_SCAN, self._tree_n // 8):
            self._tree = build_tree(self._points._data[:n])
            self._tree_n = n
        return self._tree


_isfinite = np.isfinite


def build_tree(points: np.ndarray) -> tuple:
    """The k-d tree over ``points``: (its points in leaf order, their indices, each node's
    first and last row, first child (-1: a leaf), box low and high corners)."""
    return _build(np.ascontiguousarray(points, dtype=float), _LEAF)


def load_compiled() -> None:
    """Load (or compile) the tree's kernels now rather than on first use (benchmarks call it)."""
    index = ModelIndex(3, min_buffer=4)
    index.extend(np.linspace(0.0, 1.0, 120).reshape(40, 3))
    index.query_batch(np.full((2, 3), 0.4), 3)


@compiled
def _build(points, leaf):  # pragma: no cover - compiled
    n, dim = points.shape
    cap = 2 * (n // max(leaf // 2, 1) + 1) + 1
    start = np.empty(cap, dtype=np.int64)
    stop = np.empty(cap, dtype=np.int64)
    child = np.full(cap, -1, dtype=np.int64)
    low = np.empty((cap, dim))
    high = np.empty((cap, dim))
    perm = np.arange(n)
    start[0], stop[0] = 0, n
    count, i = 1, 0
    while i < count:
        s, e = start[i], stop[i]
        for d in range(dim):
            low[i, d] = np.inf
            high[i, d] = -np.inf
        for r in range(s, e):
            for d in range(dim):
                v = points[perm[r], d]
                low[i, d] = min(low[i, d], v)
                high[i, d] = max(high[i, d], v)
        if e - s > leaf:
            axis, spread = 0, -1.0
            for d in range(dim):
                if high[i, d] - low[i, d] > spread:
                    axis, spread = d, high[i, d] - low[i, d]
            mid = (s + e) // 2
            _select(points, perm, s, e, mid, axis)
            child[i] = count
            start[count], stop[count] = s, mid
            start[count + 1], stop[count + 1] = mid, e
            count += 2
        i += 1
    ordered = np.empty((n, dim))
    for r in range(n):
        ordered[r] = points[perm[r]]
    return (
        ordered,
        perm,
        start[:count].copy(),
        stop[:count].copy(),
        child[:count].copy(),
        low[:count].copy(),
        high[:count].copy(),
    )


@compiled
def _select(points, perm, s, e, mid, axis):  # pragma: no cover - compiled
    """Reorder ``perm[s:e]`` so that its row ``mid`` holds the point of rank ``mid`` on ``axis``,
    those before it no greater and those after no less (quickselect, middle pivot)."""
    lo, hi = s, e - 1
    while lo < hi:
        pivot = points[perm[(lo + hi) // 2], axis]
        i, j = lo, hi
        while i <= j:
            while points[perm[i], axis] < pivot:
                i += 1
            while points[perm[j], axis] > pivot:
                j -= 1
            if i <= j:
                perm[i], perm[j] = perm[j], perm[i]
                i += 1
                j -= 1
        if mid <= j:
            hi = j
        elif mid >= i:
            lo = i
        else:
            return


@compiled
def _box_bound(q, low, high, node):  # pragma: no cover - compiled
    """A lower bound on the squared distance from ``q`` to any point of the node's box."""
    total = 0.0
    for d in range(q.shape[0]):
        gap = max(low[node, d] - q[d], 0.0, q[d] - high[node, d])
        total += gap * gap
    return total


@compiled
def _tree_search(
    q, k, points, ids, start, stop, child, low, high, buffer, n_tree, best_v, best_i
):  # pragma: no cover - compiled
    dim = q.shape[0]
    count = 0
    for b in range(buffer.shape[0]):
        d2 = 0.0
        for j in range(dim):
            diff = buffer[b, j] - q[j]
            d2 += diff * diff
        count = _insert(best_v, best_i, count, k, d2, n_tree + b)
    if points.shape[0] == 0:
        return count
    last = k - 1
    stack = np.empty(2 * 64, dtype=np.int64)
    bounds = np.empty(2 * 64)
    stack[0], bounds[0], top = 0, 0.0, 1
    while top > 0:
        top -= 1
        node, bound = stack[top], bounds[top]
        if count == k and bound * _BOUND_MARGIN > best_v[last]:
            continue
        first = child[node]
        if first < 0:
            for p in range(start[node], stop[node]):
                d2 = 0.0
                for j in range(dim):
                    diff = points[p, j] - q[j]
                    d2 += diff * diff
                count = _insert(best_v, best_i, count, k, d2, ids[p])
            continue
        near_b, far_b = _box_bound(q, low, high, first), _box_bound(q, low, high, first + 1)
        near, far = first, first + 1
        if far_b < near_b:
            near, far, near_b, far_b = far, near, far_b, near_b
        stack[top], bounds[top] = far, far_b  # the farther child waits: the nearer is searched first
        stack[top + 1], bounds[top + 1] = near, near_b
        top += 2
    return count


@compiled
def _tree_query_batch(
    queries, k, points, ids, start, stop, child, low, high, buffer, n_tree, out_v, out_i
):  # pragma: no cover - compiled
    for r in range(queries.shape[0]):
        _tree_search(
            queries[r], k, points, ids, start, stop, child, low, high, buffer, n_tree, out_v[r], out_i[r]
        )


@compiled
def _tree_query_fit(
    queries,
    k,
    skip,
    points,
    ids,
    start,
    stop,
    child,
    low,
    high,
    buffer,
    n_tree,
    inputs,
    outputs,
    ridge,
    residual,
):  # pragma: no cover - compiled
    m = queries.shape[0]
    dist = np.empty((m, k))
    idx = np.empty((m, k), dtype=np.int64)
    for r in range(m):
        _tree_search(
            queries[r], k, points, ids, start, stop, child, low, high, buffer, n_tree, dist[r], idx[r]
        )
    intercept, slope, res = _fit_neighbourhoods(inputs, outputs, idx[:, skip:], queries, ridge, residual)
    far = np.empty(m)
    for r in range(m):
        far[r] = math.sqrt(dist[r, k - 1])
    return far, intercept, slope, res
