"""The episodic memory's inverse look-up: exact k-nearest-neighbour indexes over its points.

:class:`NearestNeighbourIndex` answers "which stored points are nearest this query?" by the rules
of docs/design.md ("Memory"), with a compiled grid over older points and a scanned buffer of
recent ones (:mod:`saht.core.memory_grid`; :mod:`saht.core.memory_reference` computes the same
by brute force). :class:`OutcomeIndex` is one outcome subspace's index of the memory: its
normalised outcomes and the data point each came from. :class:`PolicyIndex` indexes primitives.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from saht.core._numeric import all_finite
from saht.core.memory_grid import PointGrid
from saht.core.memory_reference import nearest as nearest_reference
from saht.core.memory_reference import nearest_batch as nearest_batch_reference
from saht.core.memory_storage import GrowingArray
from saht.core.spaces import Box

__all__ = ["ContextualOutcomeIndex", "NearestNeighbourIndex", "OutcomeIndex", "PolicyIndex"]


class NearestNeighbourIndex:
    """Exact k-nearest-neighbour index over a growing set of points, of any dimension.

    The k nearest of a query are defined by the rules of docs/design.md ("Memory"): ordered by
    (squared distance summed over dimensions in their order, insertion index), so which points
    are returned never depends on how they are searched, on when the index was rebuilt, or on
    the CPU (:func:`saht.core.memory_reference.nearest` computes the same by brute force).

    Points up to ``n_tree`` live in a compiled grid (:class:`~saht.core.memory_grid.PointGrid`);
    newer ones in a buffer that is scanned. ``n_tree`` moves to the end when the buffer exceeds
    ``rebuild_factor·√n`` points (at least ``min_buffer``, at most ``max_buffer``), which keeps
    both the amortised rebuild cost and the buffer scan small. The grid is brought up to date
    only when a query needs it (newer points merged into its cells until the points double,
    then fitted again).

    Args:
        dim: dimension of the points.
        min_buffer, max_buffer, rebuild_factor: the rebuild schedule (see above).
    """

    def __init__(
        self, dim: int, min_buffer: int = 256, max_buffer: int = 8192, rebuild_factor: float = 4.0
    ) -> None:
        self.dim = dim
        self.min_buffer = min_buffer
        self.max_buffer = max_buffer
        self.rebuild_factor = rebuild_factor
        self._points = GrowingArray((dim,))
        self._grid = PointGrid(np.empty((0, dim)))
        self._n_tree = 0
        self._buffer_limit = min_buffer
        self._finite = True  # every point finite: the grid applies (else the reference answers)

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> np.ndarray:
        """All points, in insertion order (a view)."""
        return self._points.data

    def add(self, point: np.ndarray) -> int:
        """Insert one point; return its index."""
        index = self._points.append(point)
        if self._finite and not all_finite(self._points._data[index]):
            self._finite = False
        if index + 1 - self._n_tree > self._buffer_limit:
            self._rebuild()
        return index

    def extend(self, points: np.ndarray) -> None:
        """Insert several points."""
        start = len(self._points)
        self._points.extend(points)
        if self._finite and not _isfinite(self._points.data[start:]).all():
            self._finite = False
        if len(self._points) - self._n_tree > self._buffer_limit:
            self._rebuild()

    def _rebuild(self) -> None:
        """Move ``n_tree`` to the end; the grid is brought up to date when a query needs it."""
        n = len(self._points)
        self._n_tree = n
        limit = int(self.rebuild_factor * math.sqrt(n))
        self._buffer_limit = min(self.max_buffer, max(self.min_buffer, limit))

    def _current_grid(self) -> PointGrid:
        """The :class:`~saht.core.memory_grid.PointGrid` over the first ``n_tree`` points."""
        grid = self._grid
        if len(grid) != self._n_tree:
            points = self._points.data
            if len(grid) and self._n_tree < 2 * grid.built_for:
                grid = grid.extended(points[len(grid) : self._n_tree])  # same cells
            else:  # cells fitted to the points again each time they double
                grid = PointGrid(points[: self._n_tree])
            self._grid = grid
        return grid

    def state(self) -> dict:
        """Points and rebuild schedule (the grid is rebuilt from the points on load)."""
        return {
            "points": self._points.state(),
            "n_tree": self._n_tree,
            "buffer_limit": self._buffer_limit,
        }

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`: the same points and schedule, so the same queries after."""
        self._points.load_state(state["points"])
        self._n_tree = int(state["n_tree"])
        self._buffer_limit = int(state["buffer_limit"])
        self._grid = PointGrid(np.empty((0, self.dim)))
        self._finite = bool(_isfinite(self._points.data).all())

    def query(self, q: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points to ``q``: (Euclidean distances, indices), by (distance,
        insertion index); fewer when the index holds fewer points."""
        n = self._points._n
        if k > n:
            k = n
        if k <= 0:
            return np.empty(0), np.empty(0, dtype=np.intp)
        if type(q) is not np.ndarray or q.dtype != np.float64 or q.shape != (self.dim,):
            q = np.asarray(q, dtype=float).reshape(self.dim)
        if not self._finite or not all_finite(q):
            return nearest_reference(self._points.data, q, k)
        n_tree = self._n_tree
        return self._current_grid().query(q, k, self._points._data[n_tree:n], n_tree)

    def scaled_query(
        self, raw: np.ndarray, origin: np.ndarray, scale: np.ndarray, divisor: float, k: int, n_mean: int
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """:meth:`query` of ``(raw − origin) / scale`` with its distances divided by ``divisor``,
        and the mean of the first ``n_mean`` of them, in one compiled call where it can (the
        same numbers as those numpy steps one after another; the mean NaN with no point)."""
        n = self._points._n
        k = min(k, n)
        if (
            type(raw) is np.ndarray
            and raw.dtype == np.float64
            and raw.shape == (self.dim,)
            and self._finite
            and k
        ):
            n_tree = self._n_tree
            grid = self._current_grid()
            found = grid.scaled_query(
                raw, origin, scale, divisor, k, n_mean, self._points._data[n_tree:n], n_tree
            )
            if found is not None:
                return found
        dist, idx = self.query((np.asarray(raw, dtype=float) - origin) / scale, k)
        dist = dist / divisor
        near = dist[:n_mean]
        return dist, idx, float(np.add.reduce(near)) / len(near) if len(near) else math.nan

    def query_batch(self, queries: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points of each query row, by (distance, insertion index), in one
        compiled pass.

        Args:
            queries: ``(m, dim)`` (or one point).
            k: neighbours wanted (fewer when the index holds fewer points).

        Returns:
            ``(distances, indices)``, both ``(m, k')`` with k' = min(k, len(self)).
        """
        q = np.ascontiguousarray(queries, dtype=float)
        if q.ndim == 1:
            q = q[None, :]
        n, n_tree, m = self._points._n, self._n_tree, len(q)
        k = max(0, min(k, n))
        if k == 0:
            return np.empty((m, 0)), np.empty((m, 0), dtype=np.intp)
        if not self._finite or not _isfinite(q).all():
            return nearest_batch_reference(self._points.data, q, k)
        return self._current_grid().query_batch(q, k, self._points._data[n_tree:n], n_tree)


_isfinite = np.isfinite


class PolicyIndex:
    """Nearest neighbours over primitive parameter vectors (20-60 dimensions): the same rules
    and compiled search as :class:`NearestNeighbourIndex` (a grid prunes little in these
    dimensions; the search is then mostly a compiled scan in the fixed summation order)."""

    def __init__(self, dim: int) -> None:
        self.dim = dim
        self._index = NearestNeighbourIndex(dim)

    def __len__(self) -> int:
        return len(self._index)

    @property
    def primitives(self) -> np.ndarray:
        """All primitives, in insertion order (a view)."""
        return self._index.points

    def add(self, primitive: np.ndarray) -> int:
        """Insert one primitive; return its index."""
        return self._index.add(primitive)

    def query(self, q: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest primitives to ``q``: (distances, indices), by (distance, index)."""
        return self._index.query(q, k)


class OutcomeIndex:
    """Outcomes reached in one subspace Ω_i: normalised points, their data points and index."""

    def __init__(self, space: Box) -> None:
        self.space = space
        self.index = NearestNeighbourIndex(space.dim)
        self.point_ids = GrowingArray((), dtype=np.int64)
        self.low, self.range = space.low, space.range
        self.sqrt_dim = math.sqrt(space.dim)

    def normalize(self, point: np.ndarray) -> np.ndarray:
        """``space.normalize(point)`` for one point (the same arithmetic, fewer calls)."""
        return (np.asarray(point, dtype=float) - self.low) / self.range

    def nearest_with_mean(
        self, goal: np.ndarray, k: int, n_mean: int
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """The ``k`` nearest outcomes to ``goal`` (raw units): (normalised distances ÷ √dim,
        indices) and the mean of the first ``n_mean`` distances (NaN with none stored)."""
        return self.index.scaled_query(goal, self.low, self.range, self.sqrt_dim, k, n_mean)

    def add(self, outcome: np.ndarray, point_id: int) -> None:
        """Index ``outcome`` (raw units) as reached by data point ``point_id``."""
        self.index.add(self.normalize(outcome))
        self.point_ids.append(point_id)


class ContextualOutcomeIndex:
    """One subspace's outcomes in the joint (outcome, start context) space of the contextual
    memory: point ``i`` here is outcome ``i`` of the subspace's :class:`OutcomeIndex`.

    A stored outcome ω reached from start context c, and a query (ω_g, c_now), are both mapped
    to :meth:`joint` coordinates ``(ω_n/√d_ω, w·c_n/√d_c)`` (ω_n, c_n normalised to [0, 1] in
    their boxes), so that their Euclidean distance is
    ``√(‖ω_n − ω_g,n‖²/d_ω + w²·‖c_n − c_now,n‖²/d_c)``: at w = 0 the plain normalised outcome
    distance (÷√d), and each unit of w weighs a context mismatch across the context box like an
    outcome error across the outcome box.

    With a ``frame`` (the learner parameter ``context=relative``), outcomes and goals are first
    expressed in the frame of the context they start from (the world's
    :meth:`~saht.envs.base.Environment.relative_outcome`) and normalised in the frame's box: a
    stored ω from c becomes ``f(ω, c)``, a query ω_g from c_now becomes ``f(ω_g, c_now)``.

    Args:
        space: the outcome subspace Ω_i.
        context_space: the world's context space.
        weight: w, the weight of the context in the joint distance.
        frame: ``(box, f)``: the box of the relative outcomes and ``f(outcomes, contexts)``,
            mapping raw outcomes ``(..., d_ω)`` from raw contexts ``(..., d_c)`` to the frame
            (None: outcomes as they are).
    """

    def __init__(
        self,
        space: Box,
        context_space: Box,
        weight: float,
        frame: tuple[Box, Callable[[np.ndarray, np.ndarray], np.ndarray]] | None = None,
    ) -> None:
        self.index = NearestNeighbourIndex(space.dim + context_space.dim)
        box = space if frame is None else frame[0]
        self.to_frame = None if frame is None else frame[1]
        self.low, self.range, self.sqrt_dim = box.low, box.range, math.sqrt(space.dim)
        self.context_low, self.context_range = context_space.low, context_space.range
        self.context_scale = weight / math.sqrt(context_space.dim)

    def joint(self, outcome: np.ndarray, context: np.ndarray) -> np.ndarray:
        """The joint coordinates of ``outcome`` (raw, ``(..., d_ω)``) from ``context`` (raw)."""
        outcome, context = np.asarray(outcome, dtype=float), np.asarray(context, dtype=float)
        if self.to_frame is not None:
            outcome = np.asarray(self.to_frame(outcome, context), dtype=float)
        outcome_part = (outcome - self.low) / self.range / self.sqrt_dim
        context_part = (context - self.context_low) / self.context_range
        context_part = self.context_scale * context_part
        if outcome_part.ndim > context_part.ndim:
            context_part = np.broadcast_to(context_part, (*outcome_part.shape[:-1], context_part.shape[-1]))
        return np.concatenate([outcome_part, context_part], axis=-1)

    def add(self, outcome: np.ndarray, context: np.ndarray) -> None:
        """Index ``outcome`` reached from start context ``context`` (both raw)."""
        self.index.add(self.joint(outcome, context))
