"""The episodic memory's compiled k-NN search: a uniform grid over its older points.

:class:`~saht.core.memory.NearestNeighbourIndex` keeps its older points in a :class:`PointGrid` and
scans its newest ones. The grid's cells cover the first one or two coordinates (every dimension
uses those: a distance is never less than its part on two coordinates, so a cell far from the
query on them holds no neighbour); its points are sorted by cell and searched ring of cells by
ring around the query, single queries and batches alike, in compiled code (numba).

The answer is defined without reference to how it is searched (docs/design.md, "Memory"): the
``k`` points of least squared distance, the squared distance summed over dimensions in their
order (``((x0 - q0)² + (x1 - q1)²) + ...`` in float64), ties by insertion index (lowest first),
including which of several points tied with the k-th are returned. A cell or ring is passed
over only when it lies strictly beyond the k-th best found (with a margin for rounding), so no
tied point is missed. :mod:`saht.core.memory_reference` computes the same answer by brute force.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from saht.core._numeric import compiled

__all__ = ["GRID_AXES", "PointGrid", "load_compiled", "squared_distances"]

#: The grid's cells cover at most this many (the first) coordinates of the points.
GRID_AXES = 2

#: Points per grid cell aimed at when the grid is built.
POINTS_PER_CELL = 8.0

#: A cell is passed over only when this fraction of its distance bound is beyond the k-th best:
#: points sit in their cell up to rounding.
_BOUND_MARGIN = 1.0 - 1e-6

#: No cell is narrower than this fraction of the points' magnitude (so rounding stays far below
#: the margin above, even for points spread over a tiny width).
_MIN_CELL = 1e-6


def load_compiled() -> None:
    """Load (or compile) every compiled function of the search now rather than on first use: a
    benchmark calls it so that no timed block pays numba's one-time cost."""
    points = np.linspace(0.0, 1.0, 96).reshape(32, 3)
    for dim in (1, 2, 3):
        grid = PointGrid(points[:, :dim]).extended(points[:4, :dim] + 0.5)
        q = np.full(dim, 0.3)
        grid.query(q, 3, points[:2, :dim], len(grid))
        grid.query_batch(np.vstack([q, q]), 3, points[:2, :dim], len(grid))
    squared_distances(points, points[0])


class PointGrid:
    """A uniform grid of cells over ``points`` (the index's older points) on their first
    ``min(dim, GRID_AXES)`` coordinates, the points sorted by cell, and for every cell its
    Chebyshev distance in cells to the nearest non-empty one (so a query far from every point
    starts its ring search near them). One-dimensional points use a grid one cell high.

    Args:
        points: ``(n, dim)``, ``dim >= 1``, finite; ``n = 0`` gives an empty grid.
    """

    def __init__(self, points: np.ndarray) -> None:
        n, dim = points.shape
        axes = min(dim, GRID_AXES)
        points = np.ascontiguousarray(points, dtype=float)
        self.low = np.zeros(GRID_AXES)
        self.size = np.ones(GRID_AXES)
        if n:
            low, high, magnitude = _extent(points, axes)
            per_axis = max(1, int((n / POINTS_PER_CELL) ** (1.0 / axes)))
            size = np.maximum((high - low) / per_axis, _MIN_CELL * max(1.0, magnitude))
            self.low[:axes], self.size[:axes] = low, size
        else:
            per_axis = 1
        shape = (per_axis, per_axis if axes == 2 else 1)
        self.min_size = float(self.size[:axes].min())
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

    def _cells(self) -> tuple:
        """What the compiled searches read of the grid: its sorted points and their ids, the
        cells' starts and empty rings, the box's low corner, the cell size and the smallest."""
        return self.points, self.ids, self.starts, self.empty_rings, self.low, self.size, self.min_size

    def query(self, q: np.ndarray, k: int, buffer: np.ndarray, n_tree: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest of the grid's points and of ``buffer`` (points ``n_tree``, ``n_tree +
        1``, ...) to the finite float64 point ``q``: (distances, indices), by (distance, index);
        ``k`` at most the number of points."""
        dist = np.empty(k)
        idx = np.empty(k, dtype=np.int64)
        _grid_query(q, k, *self._cells(), buffer, n_tree, dist, idx)
        return np.sqrt(dist), idx

    def scaled_query(
        self,
        raw: np.ndarray,
        origin: np.ndarray,
        scale: np.ndarray,
        divisor: float,
        k: int,
        n_mean: int,
        buffer: np.ndarray,
        n_tree: int,
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """:meth:`query` of ``(raw − origin) / scale`` in one compiled call, the distances
        divided by ``divisor``, with the mean of the first ``n_mean`` of them (as
        ``np.add.reduce(d[:n_mean]) / len(d[:n_mean])``); None when that query is not finite
        or ``n_mean`` exceeds 128. ``raw``, ``origin`` and ``scale`` are float64 vectors."""
        if n_mean > _MEAN_MAX:
            return None
        dist = np.empty(k)
        idx = np.empty(k, dtype=np.int64)
        mean = _scaled_query(
            raw, origin, scale, divisor, n_mean, k, *self._cells(), buffer, n_tree, dist, idx
        )
        return None if mean != mean else (dist, idx, mean)

    def query_batch(
        self, queries: np.ndarray, k: int, buffer: np.ndarray, n_tree: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`query` of every row of ``queries`` (``(m, dim)``, finite float64, C order) in
        one compiled call: ``(m, k)`` distances and indices."""
        m = queries.shape[0]
        dist = np.empty((m, k))
        idx = np.empty((m, k), dtype=np.int64)
        _grid_query_batch(queries, k, *self._cells(), buffer, n_tree, dist, idx)
        return np.sqrt(dist), idx


def squared_distances(points: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Squared distances of every row of ``points`` to ``q``, each summed over dimensions in
    their order (compiled; :func:`saht.core.memory_reference.squared_distances` in numpy)."""
    out = np.empty(points.shape[0])
    _squared_distances(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(q, dtype=float), out)
    return out


@compiled
def _squared_distances(points, q, out):  # pragma: no cover - compiled
    """``out[p]`` = Σ_j (points[p, j] − q[j])², summed in the order of j."""
    for p in range(points.shape[0]):
        d2 = 0.0
        for j in range(q.shape[0]):
            diff = points[p, j] - q[j]
            d2 += diff * diff
        out[p] = d2


@compiled
def _extent(points, axes):  # pragma: no cover - compiled
    """Per grid axis the minimum and maximum of the points, and their largest absolute
    coordinate on those axes."""
    low = points[0, :axes].copy()
    high = points[0, :axes].copy()
    magnitude = 0.0
    for p in range(points.shape[0]):
        for j in range(axes):
            x = points[p, j]
            low[j] = min(low[j], x)
            high[j] = max(high[j], x)
            magnitude = max(magnitude, abs(x))
    return low, high, magnitude


@compiled
def _cell_of(point, low, size, nx, ny):  # pragma: no cover - compiled
    """The flat index (x·ny + y) of the grid cell holding ``point`` (clamped to the grid)."""
    hx = min(max(math.floor((point[0] - low[0]) / size[0]), 0), nx - 1)
    if point.shape[0] == 1:
        return hx * ny
    hy = min(max(math.floor((point[1] - low[1]) / size[1]), 0), ny - 1)
    return hx * ny + hy


@compiled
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


@compiled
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
    merged = np.empty((n + m, new_points.shape[1]))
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


@compiled
def _empty_rings(counts):  # pragma: no cover - compiled
    """Per cell, the Chebyshev distance (in cells) to the nearest cell holding points: the exact
    two-pass chessboard distance transform (0 everywhere when no cell holds any)."""
    nx, ny = counts.shape
    if counts.sum() == 0:
        return np.zeros((nx, ny), dtype=np.int64)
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


@compiled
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


@compiled
def _search(
    q, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, best_v, best_i
):  # pragma: no cover - compiled
    """Fill ``best_v``/``best_i`` (length ``k``) with the squared distances and indices of the
    ``k`` nearest points, ascending by (squared distance, index).

    The buffer is scanned, then rings of cells around the query's cell are searched outwards,
    from the first that can hold points, until the next ring lies beyond the k-th best; a cell
    of a ring that lies beyond it is passed over.
    """
    dim = q.shape[0]
    count = 0
    for b in range(buffer.shape[0]):
        d2 = 0.0
        for j in range(dim):
            diff = buffer[b, j] - q[j]
            d2 += diff * diff
        count = _insert(best_v, best_i, count, k, d2, n_tree + b)
    nx, ny = empty_rings.shape
    home = _cell_of(q, low, size, nx, ny)
    hx, hy = home // ny, home % ny
    last = k - 1
    for ring in range(empty_rings[hx, hy], max(nx, ny)):
        if count == k and ring > 0:
            bound = (ring - 1) * min_size * _BOUND_MARGIN
            if bound * bound > best_v[last]:
                break
        for x in range(max(hx - ring, 0), min(hx + ring, nx - 1) + 1):
            edge = x == hx - ring or x == hx + ring
            step = 1 if edge or ring == 0 else 2 * ring
            gap_x = _gap(q[0], x, nx, low[0], size[0])
            for y in range(hy - ring, hy + ring + 1, step):
                if 0 <= y < ny:
                    if count == k:  # a cell wholly beyond the k-th best is passed over
                        gap_y = _gap(q[1], y, ny, low[1], size[1]) if dim >= 2 else 0.0
                        if (gap_x * gap_x + gap_y * gap_y) * _BOUND_MARGIN > best_v[last]:
                            continue
                    cell = x * ny + y
                    for p in range(starts[cell], starts[cell + 1]):
                        d2 = 0.0
                        for j in range(dim):
                            diff = points[p, j] - q[j]
                            d2 += diff * diff
                        count = _insert(best_v, best_i, count, k, d2, ids[p])
    return count


@compiled
def _grid_query(
    q, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, out_v, out_i
):  # pragma: no cover - compiled
    """:func:`_search` for one query."""
    return _search(q, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, out_v, out_i)


_MEAN_MAX = 128  # the longest mean _pairwise_sum sums in numpy's order


@compiled
def _scaled_query(
    raw,
    origin,
    scale,
    divisor,
    n_mean,
    k,
    points,
    ids,
    starts,
    empty_rings,
    low,
    size,
    min_size,
    buffer,
    n_tree,
    out_v,
    out_i,
):  # pragma: no cover - compiled
    """:func:`_search` for the query ``(raw − origin) / scale``, its distances made
    ``√d² / divisor`` and the mean of the first ``n_mean`` of them returned (summed in
    ``np.add.reduce``'s order, :func:`_pairwise_sum`); NaN, and nothing searched, when the
    query is not finite."""
    q = (raw - origin) / scale
    for j in range(q.shape[0]):
        if not math.isfinite(q[j]):
            return math.nan
    _search(q, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, out_v, out_i)
    for i in range(k):
        out_v[i] = math.sqrt(out_v[i]) / divisor
    n = min(n_mean, k)
    return _pairwise_sum(out_v, 0, n) / n


@compiled
def _pairwise_sum(values, start, n):  # pragma: no cover - compiled
    """``np.add.reduce(values[start:start + n])`` of a contiguous float64 vector of at most 128
    values, in numpy's order: a plain loop under 8 values, else 8 running sums (numpy halves
    longer vectors first: :meth:`PointGrid.scaled_query` asks for no more than 128)."""
    if n < 8:
        total = 0.0
        for i in range(n):
            total += values[start + i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < n - n % 8:
        r0 += values[start + i]
        r1 += values[start + i + 1]
        r2 += values[start + i + 2]
        r3 += values[start + i + 3]
        r4 += values[start + i + 4]
        r5 += values[start + i + 5]
        r6 += values[start + i + 6]
        r7 += values[start + i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[start + i]
        i += 1
    return total


@compiled
def _grid_query_batch(
    queries, k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, out_v, out_i
):  # pragma: no cover - compiled
    """:func:`_search` for every row of ``queries``, into the rows of ``out_v``/``out_i``."""
    for r in range(queries.shape[0]):
        row_v, row_i = out_v[r], out_i[r]
        _search(
            queries[r], k, points, ids, starts, empty_rings, low, size, min_size, buffer, n_tree, row_v, row_i
        )


@compiled
def _gap(v, cell, cells, low, size):  # pragma: no cover - compiled
    """How far coordinate ``v`` lies from cell ``cell`` of an axis (0 inside). The first and the
    last cell reach to infinity: points outside the grid's box are kept in them."""
    start = low + cell * size if cell > 0 else -math.inf
    stop = low + (cell + 1) * size if cell < cells - 1 else math.inf
    return max(0.0, start - v, v - stop)
