"""A growing point set with batched exact k-nearest-neighbour queries (a model's data).

Older points live in a scipy cKDTree (``balanced_tree=False``), newer ones in a brute-force
buffer; the tree is rebuilt when the buffer passes ``rebuild_factor·√n`` points (PERF-NOTES).
Unlike :class:`saht.memory.NearestNeighbourIndex`, queries come in batches: one call answers
every neighbourhood an RRT step or a competence test needs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from saht.memory import GrowingArray

__all__ = ["BatchIndex", "OccupancyGrid"]


class BatchIndex:
    """Exact k-NN over a growing set of low-dimensional points, queried in batches.

    Args:
        dim: dimension of the points.
        min_buffer, max_buffer, rebuild_factor: the tree's rebuild schedule.
    """

    def __init__(self, dim: int, min_buffer: int = 64, max_buffer: int = 2048,
                 rebuild_factor: float = 2.0) -> None:
        self.dim = dim
        self.min_buffer = min_buffer
        self.max_buffer = max_buffer
        self.rebuild_factor = rebuild_factor
        self._points = GrowingArray((dim,))
        self._tree: cKDTree | None = None
        self._n_tree = 0
        self._limit = min_buffer

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> np.ndarray:
        """All points in insertion order (a view)."""
        return self._points.data

    def add(self, point: np.ndarray) -> None:
        """Insert one point."""
        self._points.append(point)
        if len(self._points) - self._n_tree > self._limit:
            self._rebuild()

    def extend(self, points: np.ndarray) -> None:
        """Insert several points."""
        if len(points):
            self._points.extend(points)
            if len(self._points) - self._n_tree > self._limit:
                self._rebuild()

    def _rebuild(self) -> None:
        n = len(self._points)
        self._tree = cKDTree(self._points.data.copy(), balanced_tree=False, compact_nodes=False)
        self._n_tree = n
        limit = int(self.rebuild_factor * math.sqrt(n))
        self._limit = min(self.max_buffer, max(self.min_buffer, limit))

    def _query_one(self, q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`query` for a single point (1-D arithmetic, less overhead)."""
        n, n_tree = len(self._points), self._n_tree
        parts_d, parts_i = [], []
        if n_tree:
            d, i = self._tree.query(q, k=min(k, n_tree))
            parts_d.append(np.atleast_1d(d))
            parts_i.append(np.atleast_1d(i))
        if n > n_tree:
            diff = self._points._data[n_tree:n] - q
            d = np.sqrt((diff * diff).sum(axis=1))
            i = np.arange(n_tree, n)
            if len(d) > k:
                keep = np.argpartition(d, k - 1)[:k]
                d, i = d[keep], i[keep]
            parts_d.append(d)
            parts_i.append(i)
        d = np.concatenate(parts_d) if len(parts_d) > 1 else parts_d[0]
        i = np.concatenate(parts_i) if len(parts_i) > 1 else parts_i[0]
        order = np.argsort(d, kind="stable")[:k]
        return d[order][None, :], i[order][None, :]

    def query(self, queries: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each query row, nearest first.

        Args:
            queries: ``(m, dim)``.
            k: neighbours wanted (fewer when the index holds fewer points).

        Returns:
            ``(distances, indices)``, both ``(m, k')`` with k' = min(k, len(self)). Equal
            distances keep a fixed order (tree first, then the buffer), so results are
            deterministic.
        """
        q = np.asarray(queries, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        n, n_tree, m = len(self._points), self._n_tree, len(q)
        k = min(k, n)
        if k == 0:
            return np.empty((m, 0)), np.empty((m, 0), dtype=np.intp)
        if m == 1:
            return self._query_one(q[0], k)
        if n_tree:
            kt = min(k, n_tree)
            d, i = self._tree.query(q, k=kt)
            if kt == 1:
                d, i = d[:, None], i[:, None]
            if n == n_tree:
                return d, i
        buffer = self._points._data[n_tree:n]
        sq = np.einsum("nd,nd->n", buffer, buffer)
        d2 = (q * q).sum(axis=1)[:, None] - 2.0 * (q @ buffer.T) + sq[None, :]
        buffer_d = np.sqrt(np.maximum(d2, 0.0))
        buffer_i = np.broadcast_to(np.arange(n_tree, n), buffer_d.shape)
        if n_tree:
            d, i = np.concatenate((d, buffer_d), axis=1), np.concatenate((i, buffer_i), axis=1)
        else:
            d, i = buffer_d, buffer_i
        if k == 1:
            j = np.argmin(d, axis=1)
            rows1 = np.arange(m)
            return d[rows1, j][:, None], i[rows1, j][:, None]
        rows = np.arange(m)[:, None]
        if d.shape[1] > k:
            part = np.argpartition(d, k - 1, axis=1)[:, :k]
            d, i = d[rows, part], i[rows, part]
        order = np.argsort(d, axis=1, kind="stable")
        return d[rows, order], i[rows, order]


class OccupancyGrid:
    """Which cells of a low-dimensional box hold at least one point: a constant-time test of
    "is there a point within about ``cell`` of q" (the planner's reachability check).

    Args:
        low, high: the box (points outside are clipped to it).
        cell: the cell width; a query is occupied when its cell or a neighbouring one holds a
            point, i.e. a point lies within about 1.5 cells per dimension.
    """

    def __init__(self, low: np.ndarray, high: np.ndarray, cell: float) -> None:
        self.low = np.asarray(low, dtype=float)
        self.cell = float(cell)
        self.shape = tuple(int(v) for v in np.ceil((np.asarray(high) - self.low) / cell) + 1)
        self._hits = np.zeros(self.shape, dtype=bool)
        self._dilated = np.zeros(self.shape, dtype=bool)

    def _cells(self, points: np.ndarray) -> np.ndarray:
        cells = np.floor((np.atleast_2d(points) - self.low) / self.cell).astype(int)
        return np.clip(cells, 0, np.array(self.shape) - 1)

    def extend(self, points: np.ndarray) -> None:
        """Mark the cells of ``points`` (and their neighbours in the dilated map)."""
        if len(points) == 0:
            return
        cells = self._cells(points)
        self._hits[tuple(cells.T)] = True
        dim = cells.shape[1]
        for offset in np.ndindex(*(3,) * dim):
            shifted = np.clip(cells + np.array(offset) - 1, 0, np.array(self.shape) - 1)
            self._dilated[tuple(shifted.T)] = True

    def occupied(self, points: np.ndarray) -> np.ndarray:
        """For each point, whether a stored point lies in its cell or a neighbouring one."""
        return self._dilated[tuple(self._cells(points).T)]
