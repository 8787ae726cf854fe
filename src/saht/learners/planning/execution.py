"""Execution of CHIME's plans through the model hierarchy H (docs/algorithms.md §5).

:class:`Executor` turns a goal into primitives closed loop: plan (:mod:`~saht.learners.planning.planner`),
then for each waypoint ask the model's inverse for the feature to produce; a primitive is executed,
an outcome of a lower space is reached recursively through the model controlling that space
(sub-planning), and a context the model needs (e.g. where the robot must stand to push an object)
is set first the same way. No space is controlled twice in one recursion. After every primitive
the real state is observed (the ``act`` callback also judges the move, see
:func:`monitor_transition`, which learns the obstacles); a failed step makes the executor re-plan,
with the obstacles learned so far. The executor keeps a :class:`SubgoalChain` of every plan it
followed (:attr:`Executor.trace`, for pictures: ``saht render`` draws the waypoints); keeping it
changes nothing the executor computes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from saht.core._numeric import clip as _clip  # np.clip's ufunc: same results, less overhead
from saht.core._numeric import norm as _norm
from saht.core.ranges import Range, check_ranges
from saht.learners.models.hierarchy import ModelHierarchy, ModelRecord
from saht.learners.models.model import Model
from saht.learners.models.spec import InverseResult
from saht.learners.planning.obstacles import ObstacleMap
from saht.learners.planning.planner import Plan, Planner
from saht.learners.planning.recall import run_recalled

__all__ = ["ExecutionParams", "Executor", "SubgoalChain", "monitor_transition"]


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
            distance away from Ω_i's current value (approach an object without pushing it);
            0: no disc (CHIME without its prior ``keep-away``, :mod:`saht.learners.models.priors`).
    """

    goal_tolerance: float = 0.02
    max_replans: int = 3
    failure_ratio: float = 0.5
    obstacle_offset: float = 0.015
    clear_radius: float = 0.008
    context_tolerance: float = 0.03
    clearance: float = 0.85

    #: The range of every numeric parameter (:mod:`saht.core.ranges`), checked before a run.
    RANGES: ClassVar[dict[str, Range]] = {
        "goal_tolerance": Range(0, 10, low_open=True),
        "max_replans": Range(0, 1000),
        "failure_ratio": Range(0, 100),
        "obstacle_offset": Range(0, 10),
        "clear_radius": Range(0, 10),
        "context_tolerance": Range(0, 10),
        "clearance": Range(0, 1),
    }

    def __post_init__(self) -> None:
        check_ranges(self)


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
        macros: a :class:`~saht.learners.planning.macros.MacroLibrary` (the unified ``saht``):
            before planning model steps towards the goal's own space, a chain of learned
            sequences is sought and, if found, executed closed loop (repaired beyond
            ``repair_tolerance``); None: CHIME's planner only.
        repair_tolerance: see ``macros``.

    Attributes:
        plans: every plan made, in order.
        trace: the chain of subgoals the planner chose through H: a :class:`SubgoalChain` of
            every plan made, in order (a record only: nothing reads it while executing).
        used: primitives run.
        inverse_queries: inverse-model look-ups made (the executor's share of the planning work;
            the planner's own is each plan's ``nodes`` and ``queries``).
        planning_seconds: time spent planning and inverting (process time, a measurement only:
            nothing reads it while executing).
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
    macros: object | None = None
    repair_tolerance: float = 0.05
    plans: list[Plan] = field(default_factory=list)
    used: int = 0
    trace: list[SubgoalChain] = field(default_factory=list)
    inverse_queries: int = 0
    planning_seconds: float = 0.0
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
        if self.macros is not None and options and not controlled and not self._close(space, goal, tolerance):
            self._run_macros(options[0], space, goal, len(controlled))
        for attempt in range(self.params.max_replans + 1):
            if self._close(space, goal, tolerance) or self.exhausted or not options:
                break
            chosen = options[attempt % len(options)]  # after a failure, try the next model
            if chosen.spec.feature in controlled:
                return False
            used = self.used
            clock = time.process_time()
            plan = self.planner.plan(
                chosen.model,
                self.state[space],
                goal,
                self.rng,
                self.obstacle_map(space),
                self._discs.get(space, ()),
            )
            self.planning_seconds += time.process_time() - clock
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

    def _run_macros(self, chosen: ModelRecord, space: str, goal: np.ndarray, depth: int) -> None:
        """Seek a chain of macro-actions to ``goal`` and run it closed loop (see ``macros``).
        Only for the goal's own space (not for the moves a higher plan asks of a lower space:
        a push, or setting a context near an object, where stored sequences know nothing of
        the object and its keep-away disc), and not while a keep-away disc holds."""
        if chosen.spec.feature == space or self.exhausted or self._discs.get(space):
            return
        clock = time.process_time()
        found = self.macros.plan(chosen, self.state, goal, self.budget - self.used, self.obstacle_map(space))
        self.planning_seconds += time.process_time() - clock
        if found is None:
            return
        plan = Plan(
            found.waypoints, "reached", found.nodes, found.nodes, found.queries, len(found.waypoints) - 1
        )
        self.plans.append(plan)
        chain = SubgoalChain(space, plan.waypoints, plan.status, depth, self.used, self.used)
        self.trace.append(chain)
        run_recalled(self, found.primitives, self.repair_tolerance, True)
        chain.last = self.used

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
        if not free:
            return self._look_up(model, self._wanted(model, target), context)
        wanted = self._look_up(model, self._wanted(model, target), context, True)
        if wanted is None:
            return None
        if _norm(wanted.contexts - context) <= self.params.context_tolerance:
            return wanted  # the current context will do
        if not self._set_contexts(model, wanted.contexts, controlled | {spec.outcome}):
            return None
        return self._look_up(model, self._wanted(model, target), model.context_of(self.state))

    def _look_up(
        self, model: Model, wanted: np.ndarray, context: np.ndarray, contexts: bool = False
    ) -> InverseResult | None:
        """One inverse-model look-up (counted in :attr:`inverse_queries`, timed)."""
        clock = time.process_time()
        self.inverse_queries += 1
        found = model.inverse(wanted, context, contexts, self.learning)
        self.planning_seconds += time.process_time() - clock
        return found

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
            if relative and self.params.clearance > 0:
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
