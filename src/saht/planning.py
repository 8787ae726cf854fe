"""CHIME's planner and the execution of plans through the model hierarchy (docs/algorithms.md §5).

**Planner.** An RRT-like tree in a model's outcome space (normalised coordinates) rooted at the
current state: each iteration samples the goal with probability ``goal_bias``, otherwise a point
around the segment start → goal, and extends the nearest node towards it by at most one model
step, if the inverse model says that step is reachable (some reached outcome change lies within
``reach_tolerance`` of it) and the move does not run into a remembered obstacle. Obstacles are the
places where earlier moves failed (:class:`ObstacleMap`). Planning is skipped (one direct step)
while the model holds fewer than ``min_points`` points.

**Execution.** :class:`Executor` turns a goal into primitives closed loop: plan, then for each
waypoint ask the model's inverse for the feature to produce; a primitive is executed, an outcome of
a lower space is reached recursively through the model controlling that space (sub-planning), and
a context the model needs (e.g. where the robot must stand to push an object) is set first the
same way. No space is controlled twice in one recursion. After every primitive the real state is
observed (the ``act`` callback also judges the move, see
:func:`saht.planning.monitor_transition`); a failed step makes the executor re-plan, with the
obstacles learned so far. The executor keeps a :class:`SubgoalChain` of every plan it followed
(:attr:`Executor.trace`, for pictures: ``saht render`` draws the waypoints); keeping it changes
nothing the executor computes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from saht._numeric import clip as _clip  # np.clip's ufunc: same results, less overhead
from saht._numeric import norm as _norm
from saht._numeric import row_norms
from saht.models.hierarchy import ModelHierarchy, ModelRecord
from saht.models.model import InverseResult, Model
from saht.models.restore import check_array, check_keys

__all__ = [
    "PlannerParams",
    "ExecutionParams",
    "ObstacleMap",
    "Plan",
    "Planner",
    "Executor",
    "SubgoalChain",
    "monitor_transition",
]


@dataclass(frozen=True)
class PlannerParams:
    """The planner's numbers (docs/algorithms.md §5; *ours* where marked).

    Attributes:
        goal_bias: probability of sampling the goal itself (0.2).
        segment_spread: other samples are a uniform point of the segment start → goal plus
            Gaussian noise of this × max(segment length, step) (*ours*).
        max_iterations: tree extensions tried before giving up (*ours*).
        batch: samples drawn and checked together per round of tree growth (*ours*).
        min_points: below this many model points, no planning: one direct step (20).
        step_fraction: tree steps are this fraction of the model's typical large step (*ours*).
        obstacle_radius: a move passing closer than this to an obstacle point is blocked
            (normalised units, *ours*).
    """

    goal_bias: float = 0.2
    segment_spread: float = 0.5
    max_iterations: int = 160
    batch: int = 24
    min_points: int = 20
    step_fraction: float = 0.9
    obstacle_radius: float = 0.025


@dataclass(frozen=True)
class ExecutionParams:
    """The numbers of closed-loop execution (*ours*).

    Attributes:
        goal_tolerance: a goal is reached within this normalised distance.
        max_replans: re-planning attempts after a failed step.
        failure_ratio: a move that covers less than this fraction of the intended change failed.
        obstacle_offset: a failed move's obstacle point lies this far beyond where it stopped.
        clear_radius: a move that went as predicted forgets obstacle points this close to its
            path.
        context_tolerance: a needed context farther than this from the current one is set first.
        clearance: while setting a context relative to Ω_i, keep this fraction of the needed
            distance away from Ω_i's current value (approach an object without pushing it).
    """

    goal_tolerance: float = 0.02
    max_replans: int = 3
    failure_ratio: float = 0.5
    obstacle_offset: float = 0.015
    clear_radius: float = 0.008
    context_tolerance: float = 0.03
    clearance: float = 0.85


class ObstacleMap:
    """Remembered obstacles of one outcome space: points where moves failed (normalised).

    Args:
        radius: moves passing closer than this to a point are blocked.
    """

    def __init__(self, radius: float = 0.025) -> None:
        self.radius = radius
        self._points = np.empty((0, 0))

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> np.ndarray:
        """The obstacle points, ``(n, dim)``."""
        return self._points

    def add(self, point: np.ndarray) -> None:
        """Remember an obstacle point (ignored if one lies within half a radius)."""
        point = np.asarray(point, dtype=float)
        if len(self._points) == 0:
            self._points = point[None, :].copy()
            return
        if np.min(np.sum((self._points - point) ** 2, axis=1)) < (0.5 * self.radius) ** 2:
            return
        self._points = np.vstack([self._points, point])

    def clear(self, a: np.ndarray, b: np.ndarray, radius: float) -> None:
        """Forget the obstacle points a successful move a → b passed within ``radius`` of."""
        if len(self._points):
            _, closest, _ = _segment_geometry(a[None, :], b[None, :], self._points)
            keep = closest[0] >= radius
            if not keep.all():
                self._points = self._points[keep]

    def state(self) -> dict:
        """The learned obstacle points of this outcome space (the radius comes from the
        planner's configuration)."""
        return {"points": self._points.copy()}

    def load_state(self, state: object, what: str = "obstacle map", dim: int | None = None) -> None:
        """Restore :meth:`state` (points of ``dim`` coordinates when given).

        Raises:
            KeyError, TypeError, ValueError: the state is not a set of points (named ``what``).
        """
        points = check_array(
            check_keys(state, ("points",), what)["points"], f"{what}.points", (None, None), "f"
        )
        if len(points) and points.shape[1] != (dim or max(points.shape[1], 1)):
            raise ValueError(
                f"{what}.points: expected points of {dim or 'some'} coordinates, got shape {points.shape}"
            )
        self._points = points.copy()

    def copy(self) -> ObstacleMap:
        """An independent copy (evaluation plans with the learned map without changing it)."""
        other = ObstacleMap(self.radius)
        other._points = self._points.copy()
        return other

    def blocked(self, a: np.ndarray, b: np.ndarray, discs: tuple[tuple[np.ndarray, float], ...] = ()) -> bool:
        """Whether the straight move a → b runs into an obstacle point or a disc."""
        return bool(self.blocked_many(a[None, :], b[None, :], discs)[0])

    def blocked_many(
        self, a: np.ndarray, b: np.ndarray, discs: tuple[tuple[np.ndarray, float], ...] = ()
    ) -> np.ndarray:
        """For each move a[i] → b[i], whether it runs into an obstacle point or a disc.

        A move that only goes away from an obstacle (its closest approach is its start) is free,
        so a robot stopped against a wall can leave it.
        """
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        return _Blockers(self, discs).blocked(a, b)


class _Blockers:
    """The obstacle points and discs that block moves, each with its radius, gathered once
    (the planner checks many moves against the same set while it plans)."""

    __slots__ = ("points", "radius", "reach")

    def __init__(self, obstacles: ObstacleMap, discs: tuple[tuple[np.ndarray, float], ...] = ()) -> None:
        points, radius = obstacles._points, np.full(len(obstacles._points), obstacles.radius)
        if discs:
            extra = np.array([np.asarray(c, dtype=float) for c, _ in discs])
            points = np.vstack([points.reshape(-1, extra.shape[1]), extra])
            radius = np.concatenate([radius, [r for _, r in discs]])
        self.points, self.radius = points, radius
        self.reach = radius.max() if len(points) else 0.0

    def __len__(self) -> int:
        return len(self.points)

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For each move a[i] → b[i] (either side may be a single row, broadcast to the other's
        rows), whether it runs into a point (see :meth:`ObstacleMap.blocked_many`)."""
        m = len(b) if len(a) == 1 else len(a)
        if m == 0:
            return np.zeros(0, dtype=bool)
        points, radius = self.points, self.radius
        if len(points):  # only points near the moves' bounding box can block them
            reach = self.reach
            low = np.minimum(a.min(axis=0), b.min(axis=0)) - reach
            high = np.maximum(a.max(axis=0), b.max(axis=0)) + reach
            near = ((points >= low) & (points <= high)).all(axis=1)
            if not near.all():
                points, radius = points[near], radius[near]
        if len(points) == 0:
            return np.zeros(m, dtype=bool)
        if len(a) < m:  # _segment_geometry's einsums want full rows
            a = np.repeat(a, m, axis=0)
        elif len(b) < m:
            b = np.repeat(b, m, axis=0)
        t, closest, start = _segment_geometry(a, b, points)
        hit = (closest < radius) & (t > 0.0) & (closest < start - 1e-12)
        return hit.any(axis=1)


def _segment_geometry(
    a: np.ndarray, b: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For segments a[i] → b[i] and points p[j]: the parameter t of the closest point of each
    segment to each point, that closest distance, and the distance from the segment's start."""
    ab = b - a
    denom = np.maximum(np.einsum("id,id->i", ab, ab), 1e-18)
    ap = points[None, :, :] - a[:, None, :]
    t = np.minimum(np.maximum(np.einsum("ijd,id->ij", ap, ab) / denom[:, None], 0.0), 1.0)
    offset = ap - t[:, :, None] * ab[:, None, :]
    closest = np.sqrt(np.einsum("ijd,ijd->ij", offset, offset))
    start = np.sqrt(np.einsum("ijd,ijd->ij", ap, ap))
    return t, closest, start


def monitor_transition(
    models,
    before: dict[str, np.ndarray],
    primitive: np.ndarray,
    after: dict[str, np.ndarray],
    obstacles: dict[str, ObstacleMap],
    params: ExecutionParams,
    radius: float,
) -> list[str]:
    """Judge one executed primitive with every relative model whose outcome it concerns.

    Only primitive-level models are asked (M(robot → wheels): the learner's own body, whose
    moves are predicted precisely): a higher model's surprise (a push that went wrong) more often
    comes from its own errors than from an obstacle. A move that deviates from the model's
    confident prediction failed: an obstacle point is remembered just beyond where it stopped,
    towards the change it could not make. A move that went as predicted clears obstacle points
    on its way.

    Args:
        models: the models that may judge (the learner passes its good active models).
        before, after: the normalised states around the primitive.
        primitive: the normalised primitive.
        obstacles: the obstacle maps to update (created on demand).
        params: ``failure_ratio``, ``obstacle_offset`` and ``clear_radius``.
        radius: the obstacle radius of new maps.

    Returns:
        The outcome spaces whose move failed.
    """
    failed = []
    for model in models:
        if not (model.spec.relative and model.feature_is_primitive):
            continue
        space = model.spec.outcome
        moved = after[space] - before[space]
        verdict, predicted = model.check_move(before, primitive, after, params.failure_ratio)
        if verdict is None:
            continue
        if space not in obstacles:
            obstacles[space] = ObstacleMap(radius)
        if verdict == "failed":
            missing = predicted - moved
            direction = missing / max(_norm(missing), 1e-12)
            obstacles[space].add(after[space] + params.obstacle_offset * direction)
            failed.append(space)
        else:
            obstacles[space].clear(before[space], after[space], params.clear_radius)
    return failed


@dataclass
class Plan:
    """A plan l_f = [o_1, …, o_n]: waypoints in one outcome space, from the start to the goal.

    Attributes:
        waypoints: ``(n + 1, dim)`` normalised points, the start first.
        status: ``"reached"`` (the last waypoint is the goal), ``"direct"`` (too few points to
            plan: one straight step to the goal), ``"partial"`` (the goal was not reached: the
            path leads to the node nearest it) or ``"failed"`` (no move found at all).
        iterations: tree extensions tried.
    """

    waypoints: np.ndarray
    status: str
    iterations: int = 0

    @property
    def success(self) -> bool:
        """Whether the plan is believed to reach the goal."""
        return self.status in ("reached", "direct")

    def __len__(self) -> int:
        return max(0, len(self.waypoints) - 1)


@dataclass
class SubgoalChain:
    """The chain of subgoals the planner chose through the hierarchy H in one outcome space: one
    plan l_f = [o_1, …, o_n] the executor followed, and which primitives it drove.

    A goal's attempt gives one chain per plan: the goal's own space first (``depth`` 0), then
    every context or lower outcome set on the way down H (the robot's position behind an object
    before pushing it: ``depth`` 1), and again after each re-plan.

    Attributes:
        space: the outcome space Ω_i the plan is in.
        waypoints: ``(n + 1, dim)``: where the plan started, then its subgoals o_1 … o_n in plan
            order (the last is this level's goal when the plan reached it). Normalised in
            :attr:`Executor.trace`; in raw units of Ω_i in ``ChimeLearner.last_plan``.
        status: the plan's :attr:`Plan.status`.
        depth: how many levels of H above it are being controlled (0: the goal's space).
        first: primitives the executor had run when the plan was made.
        last: primitives it had run when it stopped following the plan (it then re-planned or
            returned): the plan drove primitives ``first + 1`` … ``last`` (none if equal).
    """

    space: str
    waypoints: np.ndarray
    status: str
    depth: int
    first: int
    last: int

    def drives(self, primitive: int) -> bool:
        """Whether the plan was being followed when primitive number ``primitive`` (from 1) ran."""
        return self.first < primitive <= self.last


class Planner:
    """RRT-like planner in a model's outcome space (see the module docstring).

    Args:
        params: the planner's numbers.
    """

    def __init__(self, params: PlannerParams | None = None) -> None:
        self.params = params or PlannerParams()

    def plan(
        self,
        model: Model,
        start: np.ndarray,
        goal: np.ndarray,
        rng: np.random.Generator,
        obstacles: ObstacleMap | None = None,
        discs: tuple[tuple[np.ndarray, float], ...] = (),
    ) -> Plan:
        """Plan from ``start`` to ``goal`` (normalised points of the model's outcome space)."""
        start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        obstacles = obstacles or ObstacleMap(self.params.obstacle_radius)
        if not model.spec.relative or len(model) < self.params.min_points:
            return Plan(np.vstack([start, goal]), "direct")
        step = max(model.step_size * self.params.step_fraction, 1e-6)
        free = _free_moves(model, step, _Blockers(obstacles, discs))
        if free(start[None, :], goal[None, :])[0]:
            return Plan(np.vstack([start, goal]), "reached")
        detour = self._detour(start, goal, step, free)
        if detour is not None:
            return Plan(np.vstack([start, detour, goal]), "reached")
        return self._grow(start, goal, step, free, rng)

    def _detour(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        step: float,
        free: Callable[[np.ndarray, np.ndarray], np.ndarray],
    ) -> np.ndarray | None:
        """A one-waypoint plan around a small obstacle, tried before growing a tree: waypoints
        one step from the start, turned ±30°, ±60°, ±90° from the goal direction (planar
        outcome spaces only; the first that connects both ways)."""
        if start.size != 2:
            return None
        towards = goal - start
        if _norm(towards) > 2 * step:
            return None
        angles = np.arctan2(towards[1], towards[0]) + _DETOUR_TURNS
        turned = np.empty((len(angles), 2))
        turned[:, 0], turned[:, 1] = np.cos(angles), np.sin(angles)
        points = _clip(start + step * turned, 0.0, 1.0)
        ok = free(start[None, :], points)
        if ok.any():
            ok[ok] = free(points[ok], goal[None, :])
        return points[int(np.flatnonzero(ok)[0])].copy() if ok.any() else None

    def _grow(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        step: float,
        free: Callable[[np.ndarray, np.ndarray], np.ndarray],
        rng: np.random.Generator,
    ) -> Plan:
        """Grow the tree in rounds of ``batch`` samples (one vectorised check per round)."""
        p = self.params
        nodes = np.empty((p.max_iterations + 2, start.size))
        parents = np.full(p.max_iterations + 2, -1)
        nodes[0], n = start, 1
        towards = goal - start
        length = _norm(towards)
        sigma = p.segment_spread * max(length, step)
        goal_row = goal[None, :]
        tried = 0
        while tried < p.max_iterations:
            m = min(p.batch, p.max_iterations - tried)
            tried += m
            along = rng.random((m, 1))
            samples = start + along * towards + sigma * rng.standard_normal((m, start.size))
            samples[rng.random(m) < p.goal_bias] = goal
            samples = np.minimum(np.maximum(samples, 0.0), 1.0)
            diff = nodes[None, :n, :] - samples[:, None, :]
            d = row_norms(diff, axis=2)
            near, dist = d.argmin(axis=1), d.min(axis=1)
            keep = dist > 1e-9
            if not keep.all():
                near, dist, samples = near[keep], dist[keep], samples[keep]
            origin = nodes[near]
            new = origin + (samples - origin) * np.minimum(1.0, step / dist)[:, None]
            added = np.flatnonzero(free(origin, new))
            if len(added):
                first, n = n, n + len(added)
                nodes[first:n], parents[first:n] = new[added], near[added]
                reach = free(nodes[first:n], goal_row)
                if reach.any():
                    nodes[n], parents[n], n = goal, first + int(np.flatnonzero(reach)[0]), n + 1
                    path = self._shortcut(self._path(nodes, parents, n - 1), free)
                    return Plan(path, "reached", tried)
        left = nodes[:n] - goal
        nearest = int(row_norms(left).argmin())
        if nearest == 0:
            return Plan(start[None, :].copy(), "failed", tried)
        path = self._shortcut(self._path(nodes, parents, nearest), free)
        return Plan(path, "partial", tried)

    @staticmethod
    def _path(nodes: np.ndarray, parents: np.ndarray, last: int) -> np.ndarray:
        chain = [last]
        while parents[chain[-1]] >= 0:
            chain.append(int(parents[chain[-1]]))
        return nodes[chain[::-1]].copy()

    @staticmethod
    def _shortcut(path: np.ndarray, free: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
        """Skip waypoints greedily: from each one, go to the farthest one reachable directly."""
        kept, i, last = [0], 0, len(path) - 1
        while i < last:
            j = i + 1
            if i + 2 <= last:  # the next waypoint is always kept when none is farther
                ok = np.flatnonzero(free(path[i : i + 1], path[i + 2 :]))
                if len(ok):
                    j = i + 2 + int(ok[-1])
            kept.append(j)
            i = j
        return path[kept]


_DETOUR_TURNS = np.radians([30, -30, 60, -60, 90, -90])


def _free_moves(
    model: Model, step: float, blockers: _Blockers
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The planner's move test: which moves a[i] → b[i] are one reachable step of ``model`` and
    hit no blocker (either side may be a single row, broadcast to the other's rows)."""
    limit = step * (1 + 1e-9)

    def free(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        move = b - a
        ok = row_norms(move) <= limit
        if len(blockers):
            ok &= ~blockers.blocked(a, b)
        if ok.any():
            if ok.all():
                return model.reachable(move)
            ok[ok] = model.reachable(move[ok])
        return ok

    return free


@dataclass
class Executor:
    """Closed-loop execution of goals through the model hierarchy H (CHIME's sequence execution).

    Args:
        hierarchy: H.
        planner: the planner.
        act: executes one raw primitive on the environment and returns the new observed state
            (normalised, every observable).
        state: the current observed state (normalised).
        obstacles: the obstacle map of each outcome space (created on demand).
        rng: randomness of planning and of exploration noise.
        budget: most primitives this executor may run.
        noise: Gaussian noise added to each primitive, as a fraction of each dimension's range
            (learning episodes; 0 in evaluation).
        params: the execution's numbers.
        learning: False in evaluation: the models' caches are left untouched.

    Attributes:
        plans: every plan made, in order.
        trace: the chain of subgoals the planner chose through H: a :class:`SubgoalChain` of
            every plan made, in order (a record only: nothing reads it while executing).
        used: primitives run.
    """

    hierarchy: ModelHierarchy
    planner: Planner
    act: Callable[[np.ndarray], dict[str, np.ndarray]]
    state: dict[str, np.ndarray]
    obstacles: dict[str, ObstacleMap]
    rng: np.random.Generator
    budget: int
    noise: float = 0.0
    params: ExecutionParams = field(default_factory=ExecutionParams)
    learning: bool = True
    plans: list[Plan] = field(default_factory=list)
    used: int = 0
    trace: list[SubgoalChain] = field(default_factory=list)
    _discs: dict[str, tuple[tuple[np.ndarray, float], ...]] = field(default_factory=dict)

    @property
    def exhausted(self) -> bool:
        """Whether the primitive budget is used up."""
        return self.used >= self.budget

    def obstacle_map(self, space: str) -> ObstacleMap:
        """The obstacle map of ``space``."""
        if space not in self.obstacles:
            self.obstacles[space] = ObstacleMap(self.planner.params.obstacle_radius)
        return self.obstacles[space]

    def run_primitive(self, primitive: np.ndarray) -> None:
        """Execute one raw primitive (plus exploration noise) and observe the new state."""
        space = self.hierarchy.log.policy_space
        if self.noise > 0:
            primitive = primitive + self.noise * space.range * self.rng.standard_normal(space.dim)
        self.state = self.act(_clip(primitive, space.low, space.high))  # space.clip(primitive)
        self.used += 1

    def reach(
        self,
        space: str,
        goal: np.ndarray,
        record: ModelRecord | None = None,
        controlled: frozenset[str] = frozenset(),
    ) -> bool:
        """Bring observable ``space`` to the normalised ``goal``, planning and re-planning.

        Args:
            space: the outcome space to control.
            goal: its wanted value (normalised).
            record: the model to control it with (default: the best active controller).
            controlled: spaces already being controlled higher up in this recursion.

        Returns:
            Whether the goal was reached (within ``goal_tolerance``).
        """
        tolerance = self.params.goal_tolerance
        options = [record] if record is not None else self.hierarchy.controllers(space, controlled)
        for attempt in range(self.params.max_replans + 1):
            if self._close(space, goal, tolerance) or self.exhausted or not options:
                break
            chosen = options[attempt % len(options)]  # after a failure, try the next model
            if chosen.spec.feature in controlled:
                return False
            used = self.used
            plan = self.planner.plan(
                chosen.model,
                self.state[space],
                goal,
                self.rng,
                self.obstacle_map(space),
                self._discs.get(space, ()),
            )
            self.plans.append(plan)
            chain = SubgoalChain(space, plan.waypoints, plan.status, len(controlled), used, used)
            self.trace.append(chain)
            if plan.status == "failed":
                return False
            completed = all(self._step(chosen, w, controlled | {space}) for w in plan.waypoints[1:])
            chain.last = self.used
            if completed and not plan.success:
                break  # the tree could not get closer: stop here
            if self.used == used and len(options) == 1:
                break  # nothing could be done: trying again would change nothing
        return self._close(space, goal, tolerance)

    def _close(self, space: str, goal: np.ndarray, tolerance: float) -> bool:
        return _norm(self.state[space] - goal) <= tolerance

    def _step(self, record: ModelRecord, target: np.ndarray, controlled: frozenset[str]) -> bool:
        """One planned move of the model's outcome space to ``target``; False if it failed."""
        if self.exhausted:
            return False
        model, spec = record.model, record.spec
        inverse = self._inverse(model, target, controlled)
        if inverse is None:
            return False
        start = self.state[spec.outcome].copy()
        if not self._produce(model, inverse.feature, controlled):
            return False
        after = self.state[spec.outcome]
        towards = target - start
        wanted = _norm(towards)
        if spec.relative and wanted > 1e-9:  # at least failure_ratio of the way
            progress = float(np.dot(after - start, towards)) / wanted
            if progress < self.params.failure_ratio * wanted:
                return False
        miss = _norm(target - after)
        return miss <= max(self.params.goal_tolerance, (1 - self.params.failure_ratio) * wanted)

    def _wanted(self, model: Model, target: np.ndarray) -> np.ndarray:
        """The outcome y the model must produce to bring its space to ``target`` from now."""
        return target - self.state[model.spec.outcome] if model.spec.relative else target

    def _inverse(self, model: Model, target: np.ndarray, controlled: frozenset[str]) -> InverseResult | None:
        """The inverse model's solution for ``target``, first setting the contexts it needs
        when they are controllable (e.g. move the robot behind the object it must push)."""
        spec = model.spec
        context = model.context_of(self.state)
        free = bool(spec.contexts) and all(
            self.hierarchy.controllable(c, controlled | {spec.outcome}) for c in spec.contexts
        )
        learning = self.learning
        if not free:
            return model.inverse(self._wanted(model, target), context, learning=learning)
        wanted = model.inverse(self._wanted(model, target), context, True, learning)
        if wanted is None:
            return None
        if _norm(wanted.contexts - context) <= self.params.context_tolerance:
            return wanted  # the current context will do
        if not self._set_contexts(model, wanted.contexts, controlled | {spec.outcome}):
            return None
        return model.inverse(self._wanted(model, target), model.context_of(self.state), learning=learning)

    def _set_contexts(self, model: Model, contexts: np.ndarray, controlled: frozenset[str]) -> bool:
        """Reach the context values ``contexts`` (model coding), one context space at a time."""
        spec = model.spec
        offset = 0
        for name, relative in zip(spec.contexts, model.relative_context, strict=True):
            dim = self.hierarchy.spaces[name].dim
            part = contexts[offset : offset + dim]
            offset += dim
            origin = self.state[spec.outcome]
            target = _unit(origin + part if relative else part)
            discs = self._discs.get(name, ())
            if relative:
                keep_away = self.params.clearance * _norm(part)
                self._discs[name] = (*discs, (origin.copy(), keep_away))
            try:
                ok = self.reach(name, target, controlled=controlled)
            finally:
                self._discs[name] = discs
            if not ok and not self._close(name, target, 2 * self.params.context_tolerance):
                return False
        return True

    def _produce(self, model: Model, feature: np.ndarray, controlled: frozenset[str]) -> bool:
        """Produce the inverse model's feature: run the primitive or reach the lower outcome."""
        spec = model.spec
        if model.feature_is_primitive:
            if self.exhausted:  # setting the contexts may have used up the budget
                return False
            self.run_primitive(model.feature_space.denormalize(feature))
            return True
        current = self.state[spec.feature]
        target = _unit(current + feature if spec.relative else feature)
        return self.reach(spec.feature, target, controlled=controlled | {spec.outcome})


def _unit(v: np.ndarray) -> np.ndarray:
    """``np.clip(v, 0.0, 1.0)`` without its overhead."""
    return _clip(v, 0.0, 1.0)
