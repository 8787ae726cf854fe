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

import copy
import math

import numba
import numpy as np

__all__ = ["MAX_DIM", "PointGrid", "load_compiled"]

#: Outcome spaces of up to this many dimensions are searched on the grid: there a sum of squares
#: has one order (d0² + d1²), so the grid's equals the tree's and the scan's (numpy's einsum) to
#: the bit; for three and more, einsum's order is its own (it may differ between CPUs).
MAX_DIM = 2

#: Points per grid cell aimed at when the grid is built.
POINTS_PER_CELL = 8.0

#: A cell is skipped only when this fraction of its distance bound is beyond the (k+1)-th best:
#: points sit in their cell up to rounding, and the tree's squared distances pass through a
#: square root and back, which may lower them by an ulp.
_BOUND_MARGIN = 1.0 - 1e-6

#: No cell is narrower than this fraction of the points' magnitude (so rounding stays far below
#: the margin above, even for points spread over a tiny width).
_MIN_CELL = 1e-6


def load_compiled() -> None:
    """Load (or compile) every compiled function of the search now rather than on first use: a
    benchmark calls it so that no timed block pays numba's one-time cost."""
    points = np.linspace(0.0, 1.0, 64).reshape(32, 2)
    grid = PointGrid(points).extended(points[:4] + 0.5)
    grid.query(np.array([0.3, 0.7]), 3, points[:2], len(grid))
    PointGrid(points[:, :1]).query(np.array([0.5]), 2, points[:0, :1], 32)


def _compiled(function):
    """``numba.njit`` with its on-disk cache (compiled once per installation), or without it
    where numba finds no writable cache directory (then compiled once per process)."""
    try:
        return numba.njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(function)


class PointGrid:
    """A uniform grid of cells over ``points`` (the index's older points), sorted by cell, and
    for every cell its Chebyshev distance in cells to the nearest non-empty one (so a query far
    from every point starts its ring search near them). One-dimensional points use a grid one
    cell high.

    Args:
        points: ``(n, dim)``, ``1 <= dim <= MAX_DIM``, finite.
    """

    def __init__(self, points: np.ndarray) -> None:
        n, dim = points.shape
        points = np.ascontiguousarray(points, dtype=float)
        low, high, magnitude = _extent(points)
        per_axis = max(1, int((n / POINTS_PER_CELL) ** (1.0 / dim)))
        size = np.maximum((high - low) / per_axis, _MIN_CELL * max(1.0, magnitude))
        shape = (per_axis, per_axis if dim == 2 else 1)
        self.low = np.zeros(2)
        self.size = np.ones(2)
        self.low[:dim], self.size[:dim] = low, size
        self.min_size = float(size.min())
        self.built_for = n
        self.points, self.ids, self.starts = _sort_by_cell(points, self.low, self.size, shape[0], shape[1])
        self.empty_rings = _empty_rings((self.starts[1:] - self.starts[:-1]).reshape(shape))

    def __len__(self) -> int:
        return len(self.ids)

    def extended(self, points: np.ndarray) -> PointGrid:
        """This grid with ``points`` added (the index's next rows: ids ``len(self)`` on), in the
        same cells: a merge, cheaper than sorting everything again. Points outside the grid's box
        go to its edge cells; the search stays exact, since the distance between two points is
        never less than between their positions clamped onto the box."""
        grown = copy.copy(self)
        nx, ny = self.empty_rings.shape
        grown.points, grown.ids, grown.starts = _merge_by_cell(
            self.points,
            self.ids,
            self.starts,
            np.ascontiguousarray(points, dtype=float),
            self.low,
            self.size,
            nx,
            ny,
        )
        grown.empty_rings = _empty_rings((grown.starts[1:] - grown.starts[:-1]).reshape(nx, ny))
        return grown

    def query(
        self, q: np.ndarray, k: int, buffer: np.ndarray, n_tree: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The ``k`` nearest of the grid's points and of ``buffer`` (points ``n_tree``, ``n_tree +
        1``, ...): (distances, indices) as :meth:`NearestNeighbourIndex.query` gives them, or
        None when the k-th and the (k+1)-th are tied or ``q`` is not finite (the caller then asks
        the tree)."""
        if q.dtype != np.float64:
            return None
        dist = np.empty(k)
        idx = np.empty(k, dtype=np.int64)
        found = _grid_query(
            q,
            k,
            self.points,
            self.ids,
            self.starts,
            self.empty_rings,
            self.low,
            self.size,
            self.min_size,
            buffer,
            n_tree,
            dist,
            idx,
        )
        if found < 0:
            return None
        return np.sqrt(dist[:found]), idx[:found]


@_compiled
def _extent(points):  # pragma: no cover - compiled
    """Per-dimension minimum and maximum of the points, and their largest absolute coordinate."""
    low = points[0].copy()
    high = points[0].copy()
    magnitude = 0.0
    for p in range(points.shape[0]):
        for j in range(points.shape[1]):
            x = points[p, j]
            low[j] = min(low[j], x)
            high[j] = max(high[j], x)
            magnitude = max(magnitude, abs(x))
    return low, high, magnitude


@_compiled
def _cell_of(point, low, size, nx, ny):  # pragma: no cover - compiled
    """The flat index (x·ny + y) of the grid cell holding ``point`` (clamped to the grid)."""
    hx = min(max(math.floor((point[0] - low[0]) / size[0]), 0), nx - 1)
    if point.shape[0] == 1:
        return hx * ny
    hy = min(max(math.floor((point[1] - low[1]) / size[1]), 0), ny - 1)
    return hx * ny + hy


@_compiled
def _sort_by_cell(points, low, size, nx, ny):  # pragma: no cover - compiled
    """The points sorted by cell (a stable counting sort), their indices, and every cell's
    first row (``starts``, one more than the cells)."""
    n = points.shape[0]
    cells = np.empty(n, dtype=np.int64)
    starts = np.zeros(nx * ny + 1, dtype=np.int64)
    for p in range(n):
        cells[p] = _cell_of(points[p], low, size, nx, ny)
        starts[cells[p] + 1] += 1
    for c in range(nx * ny):
        starts[c + 1] += starts[c]
    fill = starts[:-1].copy()
    ordered = np.empty_like(points)
    ids = np.empty(n, dtype=np.int64)
    for p in range(n):
        row = fill[cells[p]]
        fill[cells[p]] += 1
        ordered[row] = points[p]
        ids[row] = p
    return ordered, ids, starts


@_compiled
def _merge_by_cell(points, ids, starts, new_points, low, size, nx, ny):  # pragma: no cover - compiled
    """:func:`_sort_by_cell` of the points then ``new_points`` (ids ``len(points)`` on), from the
    first already sorted: each cell's old rows, then its new ones."""
    n, m, cells = points.shape[0], new_points.shape[0], nx * ny
    new_cells = np.empty(m, dtype=np.int64)
    added = np.zeros(cells, dtype=np.int64)
    for p in range(m):
        new_cells[p] = _cell_of(new_points[p], low, size, nx, ny)
        added[new_cells[p]] += 1
    merged_starts = np.empty(cells + 1, dtype=np.int64)
    merged = np.empty((n + m, points.shape[1]))
    merged_ids = np.empty(n + m, dtype=np.int64)
    fill = np.empty(cells, dtype=np.int64)
    shift = 0
    for c in range(cells):
        a, b = starts[c], starts[c + 1]
        merged_starts[c] = a + shift
        merged[a + shift : b + shift] = points[a:b]
        merged_ids[a + shift : b + shift] = ids[a:b]
        fill[c] = b + shift
        shift += added[c]
    merged_starts[cells] = n + m
    for p in range(m):
        row = fill[new_cells[p]]
        fill[new_cells[p]] += 1
        merged[row] = new_points[p]
        merged_ids[row] = n + p
    return merged, merged_ids, merged_starts


@_compiled
def _empty_rings(counts):  # pragma: no cover - compiled
    """Per cell, the Chebyshev distance (in cells) to the nearest cell holding points: the exact
    two-pass chessboard distance transform."""
    nx, ny = counts.shape
    far = nx + ny
    rings = np.where(counts > 0, 0, far)
    for x in range(nx):
        for y in range(ny):
            for dx, dy in ((-1, -1), (-1, 0), (-1, 1), (0, -1)):
                u, v = x + dx, y + dy
                if 0 <= u < nx and 0 <= v < ny and rings[u, v] + 1 < rings[x, y]:
                    rings[x, y] = rings[u, v] + 1
    for x in range(nx - 1, -1, -1):
        for y in range(ny - 1, -1, -1):
            for dx, dy in ((1, 1), (1, 0), (1, -1), (0, 1)):
                u, v = x + dx, y + dy
                if 0 <= u < nx and 0 <= v < ny and rings[u, v] + 1 < rings[x, y]:
                    rings[x, y] = rings[u, v] + 1
    return rings


@_compiled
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


@_compiled
def _grid_query(
    q, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, out_v, out_i
):  # pragma: no cover - compiled
    """Fill ``out_v``/``out_i`` with the squared distances and indices of the ``k`` nearest
    points, ascending by (squared distance, index); return how many, or -1 on a tie at the k-th
    or a query that is not finite.

    Grid points count the tree's squared distance, sqrt(d²)² (see the module docstring); buffer
    points their own d². The k + 1 best are kept, to see a tie at the k-th. Rings of cells
    around the query's cell are searched outwards, from the first that can hold points, until
    the next ring lies beyond the (k+1)-th best.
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
    nx, ny = empty_rings.shape
    home = _cell_of(q, low, size, nx, ny)
    hx, hy = home // ny, home % ny
    for ring in range(empty_rings[hx, hy], max(nx, ny)):
        if count == capacity and ring > 0:
            bound = (ring - 1) * min_size * _BOUND_MARGIN
            if bound * bound > best_v[k]:
                break
        for x in range(max(hx - ring, 0), min(hx + ring, nx - 1) + 1):
            edge = x == hx - ring or x == hx + ring
            step = 1 if edge or ring == 0 else 2 * ring
            gap_x = _gap(q[0], x, nx, low[0], size[0])
            for y in range(hy - ring, hy + ring + 1, step):
                if 0 <= y < ny:
                    if count == capacity:  # a cell wholly beyond the (k+1)-th best is skipped
                        gap_y = _gap(q[1], y, ny, low[1], size[1]) if dim == 2 else 0.0
                        if (gap_x * gap_x + gap_y * gap_y) * _BOUND_MARGIN > best_v[k]:
                            continue
                    count = _search_cell(q, x * ny + y, points, ids, starts, best_v, best_i, count, capacity)
    if count == capacity and best_v[k - 1] == best_v[k]:
        return -1
    found = min(count, k)
    for r in range(found):
        out_v[r] = best_v[r]
        out_i[r] = best_i[r]
    return found


@_compiled
def _gap(v, cell, cells, low, size):  # pragma: no cover - compiled
    """How far coordinate ``v`` lies from cell ``cell`` of an axis (0 inside). The first and the
    last cell reach to infinity: points outside the grid's box are kept in them."""
    start = low + cell * size if cell > 0 else -math.inf
    stop = low + (cell + 1) * size if cell < cells - 1 else math.inf
    return max(0.0, start - v, v - stop)


@_compiled
def _search_cell(q, cell, points, ids, starts, best_v, best_i, count, capacity):  # pragma: no cover
    """Offer every point of ``cell`` to the best list; return the new count."""
    dim = q.shape[0]
    for p in range(starts[cell], starts[cell + 1]):
        d2 = 0.0
        for j in range(dim):
            diff = points[p, j] - q[j]
            d2 += diff * diff
        t = math.sqrt(d2)
        count = _insert(best_v, best_i, count, capacity, t * t, ids[p])
    return count
