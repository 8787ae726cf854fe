"""A CHIME model M(Ω_i → O_j | C): forward and inverse local linear models (docs/algorithms.md §5).

A model maps an outcome space Ω_i to one lower feature space O_j: the primitive space Π (e.g.
M(robot → wheels)) or another observable space (e.g. M(object1 → robot)), optionally given context
spaces C (e.g. the robot's heading, or where the robot stands relative to the object). Its data
are primitive transitions of :class:`~saht.learners.models.observation.TransitionLog` (relative coding:
those in which Ω_i changed, failed moves excepted; absolute coding: those in which O_j changed,
see :meth:`Model.selects`), coded as

* outcome y: the change of Ω_i over the transition (``relative`` coding) or its value after it
  (``absolute`` coding, for outcomes such as the reward that depend on where things are);
* feature x: the primitive, or the change (relative) / the value after (absolute) of O_j;
* context c: each context space's value before the transition, taken relative to Ω_i's value
  when the coding is relative and both are the same kind of space (same bounds and labels),
  absolute otherwise (a relative context would leak Ω_i's previous value into an absolute model).

Forward model: local linear regression of y on z = (x, c) over the k nearest data points (each
input divided by its spread, so that features and contexts weigh alike in the neighbourhoods).
Inverse model: among the data points whose outcomes are nearest the wanted one, fit the local
linear map around each and invert it (damped least squares); keep the most stable solution.
Competence: the model's quality, clip((1 − e²)/exp(20·e), 0, 1), where e is the mean leave-one-out
forward-prediction error, normalised by the spread of the outcomes, plus a small multiple of the
errors' spread: 1 for a linear relation, ≈ 0 for unrelated spaces. The model's spec, numbers and
quality measure are :mod:`saht.learners.models.spec`'s (and import from here too).
"""

from __future__ import annotations

import math

import numpy as np

from saht.core._numeric import norm
from saht.core.memory import GrowingArray, NearestNeighbourIndex
from saht.learners.models.index import OccupancyGrid
from saht.learners.models.observation import TransitionLog
from saht.learners.models.fit_kernels import (
    fit_neighbourhoods,
    gather_cached_fits,
    invert_fits,
    refresh_fits,
    take_scratch_fits,
)
from saht.learners.models.regression import LocalFit
from saht.learners.models.restore import check_array, check_int, check_keys, load_index, load_rows
from saht.learners.models.spec import InverseResult, ModelParams, ModelSpec, quality, same_kind
from saht.core.spaces import Box

__all__ = ["ModelParams", "ModelSpec", "Model", "InverseResult", "quality", "same_kind"]


def _next_epoch(size: int) -> int:
    """The size after ``size`` in the sequence 1, 2, 3, … growing by 10%."""
    return max(size + 1, math.ceil(1.1 * size))


def _epoch(n: int) -> int:
    """The largest size ≤ n in the sequence 1, 2, 3, … growing by 10%."""
    size = 1
    while _next_epoch(size) <= n:
        size = _next_epoch(size)
    return size


class Model:
    """M(Ω_i → O_j | C): a forward and an inverse model fitted on the transitions where Ω_i changed.

    Args:
        spec: the spaces and coding.
        log: the transition log the model reads its data from.
        spaces: every observable space (and the primitive space), by name.
        params: the model's numbers.
        window: use only the last ``window`` qualifying transitions (None: all); correlation
            tests fit candidates on recent data only.
        null: the *null model* of the correlation test: the feature is replaced by a constant,
            so only the contexts predict the outcome. A model is only worth creating if its
            feature predicts better than that.
        read_log: read the log's transitions now; False: start without data, to
            :meth:`load_state` a checkpoint into.
    """

    def __init__(
        self,
        spec: ModelSpec,
        log: TransitionLog,
        spaces: dict[str, Box],
        params: ModelParams | None = None,
        window: int | None = None,
        null: bool = False,
        read_log: bool = True,
    ) -> None:
        self.spec = spec
        self.null = null
        self.log = log
        self.params = params or ModelParams()
        self.outcome_space = spaces[spec.outcome]
        self.feature_space = spaces[spec.feature]
        self.feature_is_primitive = spec.feature == log.policy_space.name
        self.relative_context = tuple(
            spec.relative and same_kind(spaces[c], self.outcome_space) for c in spec.contexts
        )
        self.dx = self.feature_space.dim
        self.dc = sum(spaces[c].dim for c in spec.contexts)
        self.dy = self.outcome_space.dim
        self._n_log = 0
        self._z = _model_index(self.dx + self.dc)
        self._y = _model_index(self.dy)
        self._yc = _model_index(self.dy + self.dc)
        self._after = _model_index(self.dy)
        self._event = GrowingArray((), dtype=bool)
        self._support = None
        if self.dy <= 2:  # reachability in constant time for low-dimensional outcomes
            low = -1.0 if spec.relative else 0.0
            self._support = OccupancyGrid(
                np.full(self.dy, low), np.ones(self.dy), self.params.reach_tolerance / 1.5
            )
        self._step, self._step_next = 0.0, 1
        self._cache_n = np.zeros(0)  # fits around data points, for the inverse model
        self._cache_b = np.zeros((0, self.dy))
        self._cache_a = np.zeros((0, self.dy, self.dx + self.dc))
        self._cache_r = np.zeros(0)
        self._cache_t = np.zeros(0)
        self._scratch: tuple[np.ndarray, ...] | None = None  # evaluation's fits, see _fits_at
        self._competence = (-1, 0.0)  # (data size, competence() at it)
        self._z_scale = np.ones(self.dx + self.dc)
        self._y_scale = np.ones(self.dy)
        if read_log:
            self.sync(window)

    # -- checkpoints -------------------------------------------------------------------------
    STATE_KEYS = (
        "spec",
        "null",
        "n_log",
        "z",
        "y",
        "yc",
        "after",
        "event",
        "support",
        "step",
        "step_next",
        "cache",
        "z_scale",
        "y_scale",
    )
    _CACHE_KEYS = ("n", "b", "a", "r", "t")

    def state(self) -> dict:
        """The learned state of this model M(Ω_i → O_j | C) of CHIME's hierarchy H: its spec,
        how many log transitions it has read, its data points (each index with its split between
        k-d tree and buffer), the neighbourhoods' metric, the reachability grid, the cached local
        fits of the inverse model (stale fits are used until the data grow by 10%, so they
        influence results) and the typical step."""
        cache = {key: getattr(self, f"_cache_{key}").copy() for key in self._CACHE_KEYS}
        return {
            "spec": self.spec.to_state(),
            "null": self.null,
            "n_log": self._n_log,
            "z": self._z.state(),
            "y": self._y.state(),
            "yc": self._yc.state(),
            "after": self._after.state(),
            "event": self._event.state(),
            "support": None if self._support is None else self._support.state(),
            "step": self._step,
            "step_next": self._step_next,
            "cache": cache,
            "z_scale": self._z_scale.copy(),
            "y_scale": self._y_scale.copy(),
        }

    def load_state(self, state: object, what: str | None = None) -> None:
        """Restore :meth:`state` into a model of the same spec (built with ``read_log=False``).

        Raises:
            KeyError, TypeError, ValueError: the state does not fit this model (another spec,
                missing keys, arrays of other shapes); the message names ``what`` (default: the
                model's label).
        """
        what = what or f"model {self.spec.label}"
        state = check_keys(state, self.STATE_KEYS, what)
        if ModelSpec.from_state(state["spec"], f"{what}.spec") != self.spec or state["null"] is not self.null:
            raise ValueError(f"{what}: the state is that of another model ({state['spec']})")
        self._n_log = check_int(state["n_log"], f"{what}.n_log", 0, len(self.log))
        load_index(self._z, state["z"], f"{what}.z")
        n = len(self._z)
        for name in ("y", "yc", "after"):
            load_index(getattr(self, f"_{name}"), state[name], f"{what}.{name}", n)
        load_rows(self._event, state["event"], f"{what}.event", n)
        if (state["support"] is None) != (self._support is None):
            raise ValueError(f"{what}.support: expected {'an occupancy grid' if self._support else 'none'}")
        if self._support is not None:
            self._support.load_state(state["support"], f"{what}.support")
        self._load_step(state["step"], state["step_next"], what)
        self._load_cache(state["cache"], f"{what}.cache")
        self._scratch = None
        self._competence = (-1, 0.0)
        self._z_scale = check_array(state["z_scale"], f"{what}.z_scale", (self.dx + self.dc,), "f").copy()
        self._y_scale = check_array(state["y_scale"], f"{what}.y_scale", (self.dy,), "f").copy()

    def _load_step(self, step: object, step_next: object, what: str) -> None:
        if isinstance(step, bool) or not isinstance(step, (int, float)):
            raise TypeError(f"{what}.step: expected a number, got {step!r}")
        self._step = float(step)
        self._step_next = check_int(step_next, f"{what}.step_next", 1)

    def _load_cache(self, state: object, what: str) -> None:
        cache = check_keys(state, self._CACHE_KEYS, what)
        m = len(check_array(cache["n"], f"{what}.n", (None,), "f"))
        shapes = {"n": (m,), "b": (m, self.dy), "a": (m, self.dy, self.dx + self.dc), "r": (m,), "t": (m,)}
        for key, shape in shapes.items():
            setattr(self, f"_cache_{key}", check_array(cache[key], f"{what}.{key}", shape, "f").copy())

    # -- data --------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._z)

    def sync(self, window: int | None = None) -> None:
        """Add the log's new transitions in which Ω_i changed."""
        start, end = self._n_log, len(self.log)
        self._n_log = end
        if end <= start:
            return
        rows = start + np.flatnonzero(self.selects(start, end))
        if window is not None:
            rows = self._recent(rows, window)
        if len(rows) == 0:
            return
        self._event.extend(self.log.changed[self.spec.outcome].data[rows])
        y, x, c = self.encode(rows)
        z = np.hstack([x, c])
        if len(self) == 0:  # the metric of the neighbourhoods: each input ÷ its spread
            floor = self.params.scale_floor
            self._z_scale = np.maximum(z.std(axis=0), floor) if len(z) > 1 else self._z_scale
            self._y_scale = np.maximum(y.std(axis=0), floor) if len(y) > 1 else self._y_scale
        self._z.extend(z / self._z_scale)
        self._y.extend(y)
        if self._support is not None:
            self._support.extend(y)
        self._yc.extend(np.hstack([y / self._y_scale, c / self._z_scale[self.dx :]]))
        self._after.extend(self.log.after[self.spec.outcome].data[rows])

    def _recent(self, rows: np.ndarray, window: int) -> np.ndarray:
        """The latest ``window`` rows (absolute coding: the latest ``window`` events and the
        latest ``window`` other rows, since events are rare)."""
        if self.spec.relative:
            return rows[-window:]
        event = self.log.changed[self.spec.outcome].data[rows]
        return np.sort(np.concatenate([rows[event][-window:], rows[~event][-window:]]))

    def selects(self, start: int, end: int) -> np.ndarray:
        """Which log transitions from ``start`` to ``end`` are this model's data.

        Relative coding: those where Ω_i changed (failed moves excepted): the changes to
        explain. Absolute coding: those where the feature O_j changed, each an observation of
        Ω_i's value where O_j ended (Ω_i changing with it is an *event*).
        """
        log = self.log
        if self.spec.relative:
            return log.usable(self.spec.outcome, start, end)
        if self.feature_is_primitive:
            return np.ones(end - start, dtype=bool)
        return log.changed[self.spec.feature].data[start:end].copy()

    def encode(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, x, c) of log transitions ``rows`` in this model's coding."""
        log, spec = self.log, self.spec
        before_o = log.before[spec.outcome].data[rows]
        after_o = log.after[spec.outcome].data[rows]
        y = after_o - before_o if spec.relative else after_o
        if self.null:
            x = np.zeros((len(rows), self.dx))
        elif self.feature_is_primitive:
            x = log.primitive.data[rows]
        else:
            after_f = log.after[spec.feature].data[rows]
            x = after_f - log.before[spec.feature].data[rows] if spec.relative else after_f
        c = [
            log.before[name].data[rows] - (before_o if rel else 0.0)
            for name, rel in zip(spec.contexts, self.relative_context, strict=True)
        ]
        return y, x, np.hstack(c) if c else np.empty((len(rows), 0))

    def encode_transition(
        self, before: dict[str, np.ndarray], primitive: np.ndarray, after: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """(y, z = (x, c)) of one transition given as normalised states and primitive."""
        spec = self.spec
        y = after[spec.outcome] - before[spec.outcome] if spec.relative else after[spec.outcome]
        if self.feature_is_primitive:
            x = primitive
        else:
            x = after[spec.feature] - before[spec.feature] if spec.relative else after[spec.feature]
        return y, np.concatenate([x, self.context_of(before)])

    def check_move(
        self,
        before: dict[str, np.ndarray],
        primitive: np.ndarray,
        after: dict[str, np.ndarray],
        failure_ratio: float = 0.5,
    ) -> tuple[str | None, np.ndarray]:
        """Judge a transition against the forward model (relative coding).

        Returns:
            ``(verdict, predicted change)``: the verdict is ``"failed"`` when the outcome change
            deviates from a confident prediction by more than ``failure_ratio`` of it (an
            obstacle stopped or deflected the move), ``"ok"`` when it went as predicted, None
            when the model cannot tell (no confident prediction of a sizeable change).
        """
        if not self.spec.relative or len(self) <= self.params.forward_neighbours:
            return None, np.zeros(self.dy)
        y, z = self.encode_transition(before, primitive, after)
        fit = self._neighbour_fits((z / self._z_scale)[None, :])
        predicted = fit.intercept[0]
        size = norm(predicted)
        if size < self.params.min_move or fit.residual[0] > self.params.confidence * size:
            return None, predicted
        deviation = norm(predicted - y)
        if deviation > failure_ratio * size:
            return "failed", predicted
        return ("ok" if deviation < 0.2 * size else None), predicted

    def context_of(self, state: dict[str, np.ndarray]) -> np.ndarray:
        """c for a normalised state (the model's coding of the current context)."""
        parts = [
            state[name] - (state[self.spec.outcome] if rel else 0.0)
            for name, rel in zip(self.spec.contexts, self.relative_context, strict=True)
        ]
        if len(parts) == 1:
            return parts[0]  # already a new array: what concatenating it alone would give
        return np.concatenate(parts) if parts else np.empty(0)

    @property
    def step_size(self) -> float:
        """A typical large outcome step: the 90th percentile of |y| (relative coding) over the
        first n' data points, n' the largest of 1, 2, … growing by 10% that is ≤ the data size
        (a function of the data only, whenever it is asked)."""
        n = len(self)
        if n == 0:
            return 0.0
        if n >= self._step_next:
            size = _epoch(n)
            norms = np.linalg.norm(self._y.points[:size], axis=1)
            self._step, self._step_next = float(np.quantile(norms, 0.9)), _next_epoch(size)
        return self._step

    # -- forward model -----------------------------------------------------------------------
    def _neighbour_fits(
        self, z: np.ndarray, exclude_self: bool = False, radius: bool = False, residual: bool = True
    ):
        """Local linear fits around scaled inputs ``z`` (and, with ``radius``, the distance to
        each one's farthest neighbour: the region where its fit can be trusted); without
        ``residual`` the fits' residuals are not computed (predictions need only the intercept)."""
        # A local linear map of dz inputs has dz + 1 unknowns: never fit it on fewer points
        # (k = 10 suits the playground's 2-D wheels, not the YuMi's 12-D DMPs).
        k = max(self.params.forward_neighbours, self.dx + self.dc + 2) + (1 if exclude_self else 0)
        dist, idx = self._z.query_batch(z, k)
        if exclude_self and idx.shape[1] > 1:
            dist, idx = dist[:, 1:], idx[:, 1:]
        b, a, r = fit_neighbourhoods(self._z.points, self._y.points, idx, z, self.params.ridge, residual)
        fits = LocalFit(z, b, a, r)
        return (fits, dist[:, -1]) if radius else fits

    def _fits_at(self, idx: np.ndarray, store: bool = True) -> tuple[LocalFit, np.ndarray]:
        """The local fits around data points ``idx`` and their trust radii, cached: a fit is
        refreshed once the data have grown by 10% since it was computed. With ``store=False``
        (evaluation) fresh fits are not kept in the cache, so that evaluating never changes
        learning; they are kept in a scratch cache valid while the data keep their size (a fit
        is a function of the data: the same fit as computing it again, never saved)."""
        n = len(self)
        if len(self._cache_n) < n:
            self._grow_cache(n)
        cache = (self._cache_n, self._cache_b, self._cache_a, self._cache_r, self._cache_t)
        (centre, b, a, r, t), fresh = gather_cached_fits(idx, n, cache, self._z.points)
        if not store and fresh.any():
            scratch = self._scratch_cache()
            fresh = take_scratch_fits(idx, fresh, n, scratch, (b, a, r, t))
        if fresh.any():
            rows = np.sort(idx[fresh])  # np.unique: a query's neighbours are distinct points
            fits, trust = self._neighbour_fits(self._z.points[rows], radius=True)
            computed = (fits.intercept, fits.slope, fits.residual, trust)
            refresh_fits(idx, fresh, rows, computed, (b, a, r, t), cache if store else scratch, n)
        return LocalFit(centre, b, a, r), t

    def _scratch_cache(self) -> tuple[np.ndarray, ...]:
        """The scratch cache of evaluation's fits (as the cache's arrays, each fit stamped with
        the data size it was computed at), as large as the cache."""
        size = len(self._cache_n)
        if self._scratch is None or len(self._scratch[0]) < size:
            self._scratch = tuple(np.zeros((size, *v.shape[1:])) for v in self._cache_arrays())
        return self._scratch

    def _cache_arrays(self) -> tuple[np.ndarray, ...]:
        return (self._cache_n, self._cache_b, self._cache_a, self._cache_r, self._cache_t)

    def _grow_cache(self, n: int) -> None:
        size = max(n, 2 * len(self._cache_n), 64)
        old = len(self._cache_n)
        for name, shape in (
            ("_cache_n", ()),
            ("_cache_b", (self.dy,)),
            ("_cache_a", (self.dy, self.dx + self.dc)),
            ("_cache_r", ()),
            ("_cache_t", ()),
        ):
            bigger = np.zeros((size, *shape))
            bigger[:old] = getattr(self, name)
            setattr(self, name, bigger)

    def forward(self, x: np.ndarray, c: np.ndarray | None = None) -> np.ndarray:
        """Predicted outcomes y for features x in contexts c (batched, normalised)."""
        x = np.atleast_2d(x)
        c = np.zeros((len(x), 0)) if c is None else np.atleast_2d(c)
        if len(c) != len(x):
            c = np.broadcast_to(c, (len(x), c.shape[1]))
        return self._neighbour_fits(np.hstack([x, c]) / self._z_scale, residual=False).intercept

    @property
    def outcomes(self) -> np.ndarray:
        """The outcomes y of the data points (a view)."""
        return self._y.points

    def predict_rows(self, rows: np.ndarray) -> np.ndarray:
        """Leave-one-out forward predictions of data points ``rows``."""
        return self._neighbour_fits(self._z.points[rows], exclude_self=True, residual=False).intercept

    def errors(self, rows: np.ndarray) -> np.ndarray:
        """Leave-one-out normalised forward-prediction errors of data points ``rows``."""
        if len(rows) == 0 or len(self) <= self.params.forward_neighbours:
            return np.ones(len(rows))
        z = self._z.points[rows]
        predicted = self._neighbour_fits(z, exclude_self=True, residual=False).intercept
        diff = predicted - self._y.points[rows]
        return np.linalg.norm(diff, axis=1) / math.sqrt(self.dy)

    @property
    def n_events(self) -> int:
        """Data points in which Ω_i changed."""
        return int(self._event.data.sum())

    def competence(self) -> float:
        """Global quality on the latest ``competence_samples`` data points (0 below
        ``min_points`` points or, absolute coding, events)."""
        n = len(self)
        if self._competence[0] == n:  # a function of the data: the same while they keep their size
            return self._competence[1]
        if min(n, self.n_events) < self.params.min_points:
            return 0.0
        rows = np.arange(max(0, n - self.params.competence_samples), n)
        self._competence = (n, self._quality(rows))
        return self._competence[1]

    def event_competence(self) -> float:
        """Quality on the latest data points in which Ω_i changed: how well the model explains
        the changes (the same as :meth:`competence` for relative coding, whose data are all
        changes). The correlation test compares it with the null model's."""
        if self.spec.relative:
            return self.competence()
        events = np.flatnonzero(self._event.data)
        if len(events) < self.params.min_points:
            return 0.0
        return self._quality(events[-self.params.competence_samples :])

    def _quality(self, rows: np.ndarray) -> float:
        return quality(self.errors(rows), self.params.spread_weight, self.params.sharpness)

    def local_competence(self, goal: np.ndarray) -> float:
        """Quality around a goal: on the latest ``local_points`` of the 4 × ``local_points``
        data points whose outcome ended nearest ``goal`` (so that it follows learning there)."""
        if len(self) < self.params.min_points:
            return 0.0
        _, idx = self._after.query_batch(goal[None, :], 4 * self.params.local_points)
        return self._quality(np.sort(idx[0])[-self.params.local_points :])

    # -- inverse model -----------------------------------------------------------------------
    def distance_to_data(self, y: np.ndarray) -> np.ndarray:
        """Normalised distance from each wanted outcome y to the nearest reached one."""
        d, _ = self._y.query_batch(np.atleast_2d(y), 1)
        return d[:, 0] if d.shape[1] else np.full(len(np.atleast_2d(y)), np.inf)

    @property
    def reachability_grid(self) -> OccupancyGrid | None:
        """The occupancy grid of reached outcome changes behind :meth:`reachable` (outcomes of
        ≤ 2 dimensions; None otherwise): the planner's compiled move test reads it."""
        return self._support

    def reachable(self, y: np.ndarray) -> np.ndarray:
        """Whether the inverse model can aim at each wanted outcome y: some reached outcome lies
        within about ``reach_tolerance`` of it (an occupancy grid for outcomes of ≤ 2
        dimensions, the exact nearest neighbour otherwise)."""
        y = np.atleast_2d(y)
        if self._support is not None:
            return self._support.occupied(y)
        return self.distance_to_data(y) <= self.params.reach_tolerance

    def inverse(
        self, y_goal: np.ndarray, context: np.ndarray, free_context: bool = False, learning: bool = True
    ) -> InverseResult | None:
        """The feature x (and, when the context is free, the context c) that yields ``y_goal``.

        Among the ``inverse_neighbours`` data points nearest the wanted outcome (and the current
        context, when it is fixed), fit the local linear map around each, solve it for the
        change of x (and c) by damped least squares within the map's neighbourhood (a trust
        region: a local map says nothing farther away), and keep the most stable solution: the
        smallest fit residual plus remaining mismatch (plus ``context_cost`` × the context
        change, when the context is free). A wanted outcome beyond the reached ones (not
        :meth:`reachable`) is replaced by the nearest reached one.

        ``learning=False`` (evaluation) leaves the model's caches untouched.

        Returns:
            None when the model has no data.
        """
        if len(self) == 0:
            return None
        p = self.params
        wanted = y_goal
        query = y_goal[None, :]
        if self._support is not None:
            reachable = self._support.occupied(query)[0]
        else:  # the exact nearest neighbour: reused below when the goal is out of reach
            near_d, nearest = self._y.query_batch(query, 1)
            reachable = near_d[0, 0] <= p.reach_tolerance  # (the model has data)
        if not reachable:  # aim at the nearest outcome ever reached
            if self._support is not None:
                _, nearest = self._y.query_batch(query, 1)
            y_goal = self._y.points[nearest[0, 0]]
        if free_context or self.dc == 0:
            _, idx = self._y.query_batch(y_goal[None, :], p.inverse_neighbours)
        else:
            query = np.concatenate([y_goal / self._y_scale, context / self._z_scale[self.dx :]])
            _, idx = self._yc.query_batch(query[None, :], p.inverse_neighbours)
        return self._invert(idx[0], y_goal, wanted, context, free_context, learning)

    def _invert(
        self,
        idx: np.ndarray,
        y_goal: np.ndarray,
        wanted: np.ndarray,
        context: np.ndarray,
        free_context: bool,
        learning: bool,
    ) -> InverseResult:
        """:meth:`inverse` once the data points ``idx`` whose local maps it inverts are chosen."""
        p, dx = self.params, self.dx
        fits, trust = self._fits_at(idx, store=learning)
        low = -1.0 if self.spec.relative and not self.feature_is_primitive else 0.0
        scale_x, scale_c = self._z_scale[:dx], self._z_scale[dx:]
        x, c, error = invert_fits(
            fits.centre,
            fits.intercept,
            fits.slope,
            fits.residual,
            trust,
            y_goal,
            wanted,
            context / scale_c,
            scale_x,
            scale_c,
            p.inverse_damping,
            low,
            p.context_cost,
            free_context,
        )
        return InverseResult(x, c, error)


def _model_index(dim: int) -> NearestNeighbourIndex:
    """A model's k-NN index: a shorter brute-force buffer than memory's, as its queries come in batches."""
    return NearestNeighbourIndex(dim, min_buffer=64, max_buffer=2048, rebuild_factor=2.0)
