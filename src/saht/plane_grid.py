"""An incremental grid over 2-D points for exact nearest-neighbour searches one query at a time.

:class:`PlaneGrid` serves :class:`saht.memory.NearestNeighbourIndex` for 2-D outcome subspaces
(every subspace of the bundled environments). A point is inserted in O(levels) dictionary updates
and never triggers a rebuild of the whole structure (the grid is laid anew only when the number
of points has grown fourfold), so the cost of an episode stays flat as memory grows to 10^6
points. A query is a best-first search over a pyramid of cells (each level's cells twice as wide
as the level below's; the finest cells hold the points, the coarser ones count them), in plain
Python: for the few points a k-nearest-neighbour query of a learner looks at, this costs less than
one call into a k-d tree.

Squared distances are computed as ``dx * dx + dy * dy`` in double precision, the same bits as
``numpy.einsum("ij,ij->i", diff, diff)`` and as scipy's cKDTree (tested), so the index built on this
grid returns exactly what the tree and brute-force buffer it replaces returned.
"""

from __future__ import annotations

import heapq
import math
from array import array

import numpy as np

__all__ = ["PlaneGrid"]

_SHIFT = 32  # key of cell (cx, cy): (cx << 32) + cy, unique while |cy| < 2**31
_HALF, _LOW = 1 << (_SHIFT - 1), (1 << _SHIFT) - 1
_LIMIT = 1 << 30  # cells further from the origin than this: the grid refuses the point
_MARGIN = 1e-9  # relative and absolute (in cells) slack of every pruning test
_RINGS = 2  # rings of cells looked at before the best-first search


class PlaneGrid:
    """Points of the plane in a pyramid of square cells; exact searches by squared distance.

    Args:
        points: the initial points ``(n, 2)``; point ``i`` keeps index ``i``. The cell width is
            chosen from their spread (about 3 points per occupied cell).

    Raises:
        ValueError: a point is not finite or lies absurdly far from the others (the caller then
            keeps its other search).
    """

    def __init__(self, points: np.ndarray) -> None:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if not np.isfinite(points).all():
            raise ValueError("PlaneGrid: points must be finite")
        self.built_size = len(points)
        self._choose_cells(points)
        self.xs = array("d", points[:, 0].tolist())
        self.ys = array("d", points[:, 1].tolist())
        self._fill(points)

    def __len__(self) -> int:
        return len(self.xs)

    # -- building ------------------------------------------------------------------------------
    def _choose_cells(self, points: np.ndarray) -> None:
        """Origin and cell width: ~3 points per occupied cell, ~4 cells at the top level."""
        low = points.min(axis=0) if len(points) else np.zeros(2)
        span = float((points.max(axis=0) - low).max()) if len(points) else 0.0
        width = span / math.sqrt(max(len(points), 1) / 3.0) if span > 0 else 1.0
        if span > 0 and len(points) >= 64:
            occupied = len(np.unique(self._cell_keys(points, low, 1.0 / width)))
            width *= math.sqrt(3.0 * occupied / len(points))
        self.x0, self.y0 = float(low[0]) - 0.5 * width, float(low[1]) - 0.5 * width
        self.inv = 1.0 / width
        self.width = width
        extent = span / width + 2.0
        self.levels = max(1, math.ceil(math.log2(max(extent, 2.0))))

    @staticmethod
    def _cell_keys(points: np.ndarray, low: np.ndarray, inv: float) -> np.ndarray:
        cells = np.floor((points - low) * inv).astype(np.int64)
        return (cells[:, 0] << _SHIFT) + cells[:, 1]

    def _fill(self, points: np.ndarray) -> None:
        """The finest level's point lists and every coarser level's counts."""
        self.fine: dict[int, list[int]] = {}
        self.counts: list[dict[int, int]] = [{} for _ in range(self.levels)]
        for i in range(len(points)):
            self._insert(i, self.xs[i], self.ys[i])

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        cx = math.floor((x - self.x0) * self.inv)
        cy = math.floor((y - self.y0) * self.inv)
        if not (-_LIMIT < cx < _LIMIT and -_LIMIT < cy < _LIMIT):
            raise ValueError("PlaneGrid: point too far from the grid's origin")
        return cx, cy

    def _insert(self, i: int, x: float, y: float) -> None:
        cx, cy = self._cell(x, y)
        key = (cx << _SHIFT) + cy
        cell = self.fine.get(key)
        if cell is None:
            self.fine[key] = [i]
        else:
            cell.append(i)
        for counts in self.counts:
            cx >>= 1
            cy >>= 1
            key = (cx << _SHIFT) + cy
            counts[key] = counts.get(key, 0) + 1

    def add(self, x: float, y: float) -> None:
        """Insert the next point (index ``len(self)``).

        Raises:
            ValueError: as for the constructor (nothing is inserted).
        """
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError("PlaneGrid: points must be finite")
        self._cell(x, y)
        i = len(self.xs)
        self.xs.append(x)
        self.ys.append(y)
        self._insert(i, x, y)

    # -- searching -----------------------------------------------------------------------------
    def search(self, qx: float, qy: float, need: int, below: int, budget: int) -> list | None:
        """Points near ``(qx, qy)``: at least the ``need`` nearest among those of index < ``below``.

        Looks at the query's cell and the ring of cells around it first, and only when those do
        not settle the answer searches the pyramid best first.

        Returns:
            ``[(s, i), ...]`` (s the squared distance, unordered) holding the ``need`` smallest s
            among points of index < ``below`` and every point, of any index, whose s is at most
            the largest of those (times 1 + 1e-9); or None when more than ``budget`` points had
            to be looked at (dense duplicates: the caller searches another way).
        """
        search = _Search(self, qx, qy, need, below, budget)
        found = search.rings(_RINGS)
        if found is None and not search.over_budget:
            found = _Search(self, qx, qy, need, below, budget).best_first()
        return found


class _Search:
    """One search of :meth:`PlaneGrid.search`: the best ``need`` squared distances so far and
    every point looked at."""

    def __init__(self, grid: PlaneGrid, qx: float, qy: float, need: int, below: int, budget: int) -> None:
        self.grid, self.qx, self.qy = grid, qx, qy
        self.u, self.v = (qx - grid.x0) * grid.inv, (qy - grid.y0) * grid.inv
        self.need, self.below, self.budget = need, below, budget
        self.best: list[float] = []  # max-heap (negated) of the `need` smallest s below `below`
        self.radius = math.inf  # in cells: points further than this cannot matter
        self.found: list[tuple[float, int]] = []
        self.scanned = 0
        self.over_budget = False

    def scan(self, cell: list[int]) -> bool:
        """Look at the points of one cell; False when the budget is spent."""
        self.scanned += len(cell)
        if self.scanned > self.budget:
            self.over_budget = True
            return False
        xs, ys, qx, qy, below, best, need = (
            self.grid.xs,
            self.grid.ys,
            self.qx,
            self.qy,
            self.below,
            self.best,
            self.need,
        )
        found = self.found
        changed = False
        for i in cell:
            dx = xs[i] - qx
            dy = ys[i] - qy
            s = dx * dx + dy * dy
            found.append((s, i))
            if i < below:
                if len(best) < need:
                    heapq.heappush(best, -s)
                    changed = True
                elif s < -best[0]:
                    heapq.heapreplace(best, -s)
                    changed = True
        if changed and len(best) == need:
            self.radius = math.sqrt(-best[0]) * self.grid.inv * (1 + _MARGIN) + _MARGIN
        return True

    def result(self) -> list:
        """The points looked at that are as near as the ``need``-th best (with the margin)."""
        limit = -self.best[0] * (1 + _MARGIN) if len(self.best) == self.need else math.inf
        return [pair for pair in self.found if pair[0] <= limit]

    def rings(self, rings: int) -> list | None:
        """The query's cell, then rings of cells around it, until the answer is settled (None if
        ``rings`` rings do not settle it)."""
        fine = self.grid.fine
        cx, cy = math.floor(self.u), math.floor(self.v)
        fu, fv = self.u - cx, self.v - cy
        edge = min(fu, 1.0 - fu, fv, 1.0 - fv)  # cells: distance to the own cell's border
        for r in range(rings + 1):
            for key in _ring_keys(cx, cy, r):
                cell = fine.get(key)
                if cell is not None and not self.scan(cell):
                    return None
            if self.radius <= r + edge:
                return self.result()
        return None

    def best_first(self) -> list | None:
        """Best-first search over the pyramid, from the coarsest level's occupied cells."""
        grid, u, v = self.grid, self.u, self.v
        level = grid.levels
        heap = []
        for key in grid.counts[level - 1]:
            cy = ((key + _HALF) & _LOW) - _HALF
            cx = (key - cy) >> _SHIFT
            heap.append((_cell_distance2(u, v, level, cx, cy), level, cx, cy))
        heapq.heapify(heap)
        while heap:
            d2, level, cx, cy = heapq.heappop(heap)
            if d2 > self.radius * self.radius:
                break
            if level:
                self._push_children(heap, level - 1, cx, cy)
            elif not self.scan(grid.fine[(cx << _SHIFT) + cy]):
                return None
        return self.result()

    def _push_children(self, heap: list, level: int, cx: int, cy: int) -> None:
        """Push the occupied children (at ``level``) of cell (cx, cy) that may matter."""
        cells = self.grid.counts[level - 1] if level else self.grid.fine
        limit = self.radius * self.radius
        for ccx in (2 * cx, 2 * cx + 1):
            for ccy in (2 * cy, 2 * cy + 1):
                if ((ccx << _SHIFT) + ccy) in cells:
                    d2 = _cell_distance2(self.u, self.v, level, ccx, ccy)
                    if d2 <= limit:
                        heapq.heappush(heap, (d2, level, ccx, ccy))


def _ring_keys(cx: int, cy: int, r: int) -> list[int]:
    """Keys of the cells at Chebyshev distance ``r`` from cell (cx, cy)."""
    if r == 0:
        return [(cx << _SHIFT) + cy]
    keys = [((cx + dx) << _SHIFT) + cy - r for dx in range(-r, r + 1)]
    keys += [((cx + dx) << _SHIFT) + cy + r for dx in range(-r, r + 1)]
    for dy in range(-r + 1, r):
        keys.append(((cx - r) << _SHIFT) + cy + dy)
        keys.append(((cx + r) << _SHIFT) + cy + dy)
    return keys


def _cell_distance2(u: float, v: float, level: int, cx: int, cy: int) -> float:
    """Squared distance, in finest-cell units, from (u, v) to cell (cx, cy) of ``level``."""
    size = 1 << level
    lo_x, lo_y = cx * size, cy * size
    du = lo_x - u if u < lo_x else (u - lo_x - size if u > lo_x + size else 0.0)
    dv = lo_y - v if v < lo_y else (v - lo_y - size if v > lo_y + size else 0.0)
    return du * du + dv * dv
