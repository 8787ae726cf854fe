"""The episodic memory's compiled single-point k-NN search: a uniform grid over its older points.

:class:`~saht.memory.NearestNeighbourIndex` keeps its older points in a tree and scans its
newest ones; for one query point, scipy's tree costs ~15 µs of call overhead alone, more than
the rest of a simple-arm episode's bookkeeping. For outcome spaces of at most
:data:`MAX_DIM` dimensions, :class:`PointGrid` answers the same query in one compiled call
(numba): the older points sorted by the cell of a uniform grid they fall in, searched ring of
cells by ring around the query, and the newest points scanned.

It returns exactly what the tree-and-buffer query returns. Distances are computed with the same
arithmetic as the tree (a sequential sum of squared differences; the tree's distances squared
again after their square root) and as the buffer's scan, and points are ordered by (squared
distance, index). The only case where the tree's own order could matter is a tie between the
k-th and the (k+1)-th nearest points; the search reports it and the index then asks the tree.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["MAX_DIM", "PointGrid"]

#: Outcome spaces of up to this many dimensions are searched on the grid: there a sum of squares
#: has one order (d0² + d1²), so the grid's equals the tree's and the scan's (numpy's einsum) to
#: the bit; for three and more, einsum's order is its own (it may differ between CPUs).
MAX_DIM = 2

#: Points per grid cell aimed at when the grid is built.
POINTS_PER_CELL = 4.0

#: A ring of cells is skipped only when this fraction of its distance bound is beyond the
#: (k+1)-th best: points sit in their cell up to rounding, and the tree's squared distances pass
#: through a square root and back, which may lower them by an ulp.
_BOUND_MARGIN = 1.0 - 1e-6

#: No cell is narrower than this fraction of the points' magnitude (so rounding stays far below
#: the margin above, even for points spread over a tiny width).
_MIN_CELL = 1e-6


class PointGrid:
    """A uniform grid over ``points`` (the index's older points), for :func:`_grid_query`.

    Args:
        points: ``(n, dim)``, ``1 <= dim <= MAX_DIM``, finite.
    """

    def __init__(self, points: np.ndarray) -> None:
        n, dim = points.shape
        low = points.min(axis=0)
        width = points.max(axis=0) - low
        cells = max(1, int((n / POINTS_PER_CELL) ** (1.0 / dim)))
        floor = _MIN_CELL * max(1.0, float(np.abs(points).max()))
        size = np.maximum(width / cells, floor)
        coords = np.minimum(((points - low) / size).astype(np.int64), cells - 1)
        strides = cells ** np.arange(dim - 1, -1, -1, dtype=np.int64)
        cell_of = coords @ strides
        order = np.argsort(cell_of, kind="stable")
        self.points = np.ascontiguousarray(points[order])
        self.ids = order.astype(np.int64)
        self.starts = np.searchsorted(cell_of[order], np.arange(cells**dim + 1)).astype(np.int64)
        self.low, self.size, self.cells, self.strides = low, size, cells, strides
        self.min_size = float(size.min())

    def query(
        self, q: np.ndarray, k: int, buffer: np.ndarray, n_tree: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The ``k`` nearest of the grid's points and of ``buffer`` (points ``n_tree``, ``n_tree +
        1``, ...): (distances, indices) as :meth:`NearestNeighbourIndex.query` gives them, or
        None when the k-th and the (k+1)-th are tied or ``q`` is not finite (the caller then asks
        the tree)."""
        if q.dtype != np.float64:
            return None
        dist = np.empty(k + 1)
        idx = np.empty(k + 1, dtype=np.int64)
        found = _grid_query(
            q,
            k,
            self.points,
            self.ids,
            self.starts,
            self.low,
            self.size,
            self.cells,
            self.strides,
            self.min_size,
            buffer,
            n_tree,
            dist,
            idx,
        )
        if found < 0:
            return None
        return np.sqrt(dist[:found]), idx[:found]


@numba.njit(cache=True)
def _insert(best_v, best_i, count, capacity, v, i):  # pragma: no cover - compiled
    """Insert (v, i) into the ascending (v, index) list of the ``capacity`` best; new count."""
    if count == capacity:
        last = count - 1
        if v > best_v[last] or (v == best_v[last] and i > best_i[last]):
            return count
        pos = last
    else:
        pos = count
        count += 1
    while pos > 0 and (best_v[pos - 1] > v or (best_v[pos - 1] == v and best_i[pos - 1] > i)):
        best_v[pos] = best_v[pos - 1]
        best_i[pos] = best_i[pos - 1]
        pos -= 1
    best_v[pos] = v
    best_i[pos] = i
    return count


@numba.njit(cache=True)
def _grid_query(
    q, k, points, ids, starts, low, size, cells, strides, min_size, buffer, n_tree, out_v, out_i
):  # pragma: no cover - compiled
    """Fill ``out_v``/``out_i`` with the squared distances and indices of the ``k`` nearest
    points, ascending by (squared distance, index); return how many, or -1 on a tie at the k-th.

    Grid points count the tree's squared distance, sqrt(d²)² (see the module docstring); buffer
    points their own d². The k + 1 best are kept, to see a tie at the k-th. Returns -1 for a
    query that is not finite as well.
    """
    dim = q.shape[0]
    for j in range(dim):
        if not math.isfinite(q[j]):
            return -1
    capacity = k + 1
    best_v = np.empty(capacity)
    best_i = np.empty(capacity, dtype=np.int64)
    count = 0
    for b in range(buffer.shape[0]):
        d2 = 0.0
        for j in range(dim):
            diff = buffer[b, j] - q[j]
            d2 += diff * diff
        count = _insert(best_v, best_i, count, capacity, d2, n_tree + b)
    home = np.empty(dim, dtype=np.int64)
    for j in range(dim):
        c = math.floor((q[j] - low[j]) / size[j])
        home[j] = min(max(c, 0), cells - 1)
    cell = np.empty(dim, dtype=np.int64)
    for ring in range(cells):
        if count == capacity and ring > 0:
            bound = (ring - 1) * min_size * _BOUND_MARGIN
            if bound * bound > best_v[capacity - 1]:
                break
        count = _search_ring(
            q, ring, home, cell, points, ids, starts, cells, strides, best_v, best_i, count, capacity
        )
    found = min(count, k)
    if count == capacity and best_v[k - 1] == best_v[k]:
        return -1
    for r in range(found):
        out_v[r] = best_v[r]
        out_i[r] = best_i[r]
    return found


@numba.njit(cache=True)
def _search_ring(
    q, ring, home, cell, points, ids, starts, cells, strides, best_v, best_i, count, capacity
):  # pragma: no cover - compiled
    """Visit every cell at Chebyshev distance ``ring`` from ``home``; return the new count."""
    dim = q.shape[0]
    span = 2 * ring + 1
    total = span**dim
    for flat in range(total):
        rest = flat
        on_ring = False
        inside = True
        for j in range(dim - 1, -1, -1):
            offset = rest % span - ring
            rest //= span
            c = home[j] + offset
            if c < 0 or c >= cells:
                inside = False
                break
            if offset == ring or offset == -ring:
                on_ring = True
            cell[j] = c
        if not inside or not (on_ring or ring == 0):
            continue
        flat_cell = 0
        for j in range(dim):
            flat_cell += cell[j] * strides[j]
        for p in range(starts[flat_cell], starts[flat_cell + 1]):
            d2 = 0.0
            for j in range(dim):
                diff = points[p, j] - q[j]
                d2 += diff * diff
            t = math.sqrt(d2)
            count = _insert(best_v, best_i, count, capacity, t * t, ids[p])
    return count
