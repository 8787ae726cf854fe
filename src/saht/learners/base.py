"""The SGIM-SAHT episode loop (the paper's Algorithm 1, docs/algorithms.md §2), shared by every learner.

Each episode: select a goal ω_g, a subspace and a strategy σ; build a feature sequence l_f with σ;
execute it primitive after primitive, observing the outcomes of every prefix; store them in the
episodic memory; update the competence and the interest map. Evaluation, progress display,
logging and checkpoints are callbacks (:mod:`saht.runs.callbacks`), not part of the loop.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from saht.core.competence import competence
from saht.envs.base import Environment, Outcomes
from saht.envs.checker import validate_outcomes
from saht.core.errors import ConfigError, EnvironmentFailure
from saht.core.interest import InterestConfig, Selection
from saht.learners.episode_log import EPISODE_COLUMNS, EpisodeLog
from saht.learners.batched import execute_batched, policy_executor
from saht.learners.loop_callback import Callback, call_due
from saht.core.memory import EpisodicMemory
from saht.learners.models.priors import parse_priors
from saht.core.procedures import procedure_label
from saht.core.ranges import Range, check_ranges
from saht.learners.strategies.base import FeatureSequence, Strategy

__all__ = [
    "EPISODE_COLUMNS",
    "Callback",
    "LearnerParams",
    "GoalSource",
    "UniformGoals",
    "NoGoals",
    "Learner",
    "EpisodeLog",
]


@dataclass(frozen=True)
class LearnerParams:
    """Hyper-parameters of the episode loop and its strategies (docs/algorithms.md §3-4 defaults).

    Attributes:
        max_policy_length: n_max, the longest complex policy drawn by random exploration
            (None: the environment's ``max_policy_length``).
        gamma: γ, cost of policy length in competence and inverse look-ups (SGIM-PB: 1.2).
        exploration_noise: σ of the Gaussian perturbation, as a fraction of each primitive
            dimension's range.
        random_neighbours: neighbours whose mean distance sets the probability of random
            exploration.
        random_error, random_scale: centre and scale of that distance in the sigmoid rule.
        candidates: nearest outcomes among which the cost-weighted inverse look-up chooses.
        window: the interest map's numbers (see :class:`InterestConfig`), as are ``max_points``,
            ``n_cuts``, ``min_width``, ``top_regions``, ``mode_probabilities``, ``mode3_noise``
            and ``divide_by_length``.
        teacher_cost: cost of asking a teacher (interest is divided by it).
        n_demonstrations: demonstrations each teacher holds.
        teacher_noise: noise (fraction of range) added when repeating a demonstration.
        teacher_seed: seed of the teachers' demonstrations (fixed teachers across runs).
        procedure_noise: noise (fraction of the outcome space) on a best known procedure.
        plan_budget: most primitives one planned episode may run (the unified ``saht``).
        planning_cost: cost of the planning strategy in interest maps (the unified ``saht``).
        plan_effort: primitives' worth that each plan the planner builds adds to an episode's
            length where interest is divided by the mean length (the planner's own cost).
        eval_choice: how the unified ``saht`` acts on a test goal: ``"competence"`` (plan or
            recall, whichever its records say does better around the goal), ``"plan"`` (as
            CHIME), ``"recall"`` (the best known policy, as SGIM-PB) or ``"predicted"`` (per
            goal, by H's prediction of the recalled policy against the planner's estimate).
        procedure_space: ``"hierarchy"`` (the procedures that the models of H suggest for a
            goal's subspace) or ``"all"`` (every ordered pair of subspaces, as SGIM-PB).
        priors: CHIME's priors kept by ``chime`` and ``saht`` (:mod:`saht.learners.models.priors`):
            ``"all"`` (today's CHIME), ``"none"`` or a comma-separated subset of
            ``bottom-up``, ``one-route``, ``kind-coding``, ``heading``, ``keep-away``.
        competence: the competence of ``saht``'s episodes in the model maps: ``"sgim"``
            (SGIM-PB's distance to the goal, as in the subspace map) or ``"chime"`` (CHIME's
            quality of the chosen model around the goal).
        context: what the episodic memory knows of where an episode starts: ``"none"`` (nothing:
            a policy is recalled whatever the state it will start from) or ``"start"`` (every
            stored prefix keeps the world's context at its episode's start, and every recall is
            conditioned on the current context; a procedure's second part on the context its
            first part left; needs a world that declares a context), or ``"relative"`` (as
            ``"start"``, and the subspaces the world can express relative to the start
            (:attr:`~saht.envs.base.Environment.relative_outcome_spaces`; the playground's
            positions, in the robot's start frame) are looked up in that frame), docs/design.md.
        context_weight: w, the weight of the context in the contextual memory's joint distance.
    """

    max_policy_length: int | None = None
    gamma: float = 1.0
    exploration_noise: float = 0.05
    random_neighbours: int = 5
    random_error: float = 0.05
    random_scale: float = 0.02
    candidates: int = 10
    window: int = 20
    max_points: int = 50
    n_cuts: int = 20
    min_width: float = 0.05
    top_regions: int = 10
    mode_probabilities: tuple[float, float, float] = (0.6, 0.2, 0.2)
    mode3_noise: float = 0.05
    divide_by_length: bool = False
    teacher_cost: float = 10.0
    n_demonstrations: int = 200
    teacher_noise: float = 0.01
    teacher_seed: int = 0
    procedure_noise: float = 0.05
    plan_budget: int = 12
    planning_cost: float = 1.0
    plan_effort: float = 1.0
    eval_choice: str = "competence"
    procedure_space: str = "hierarchy"
    priors: str = "all"
    competence: str = "sgim"
    context: str = "none"
    context_weight: float = 1.0

    #: The range of every numeric parameter (:mod:`saht.core.ranges`), checked before a run.
    RANGES: ClassVar[dict[str, Range]] = {
        "max_policy_length": Range(1, 100),
        "gamma": Range(1, 100),
        "exploration_noise": Range(0, 10),
        "random_neighbours": Range(1, 10_000),
        "random_error": Range(0, 100),
        "random_scale": Range(0, 100, low_open=True),
        "candidates": Range(1, 10_000),
        "window": Range(2, 1_000_000),
        "max_points": Range(2, 1_000_000),
        "n_cuts": Range(1, 1000),
        "min_width": Range(0, 0.5, high_open=True),
        "top_regions": Range(1, 1_000_000),
        "mode3_noise": Range(0, 10),
        "teacher_cost": Range(0, 1e6, low_open=True),
        "n_demonstrations": Range(1, 100_000),
        "teacher_noise": Range(0, 10),
        "teacher_seed": Range(0, 2**63 - 1),
        "procedure_noise": Range(0, 10),
        "plan_budget": Range(1, 1000),
        "planning_cost": Range(0, 1e6, low_open=True),
        "plan_effort": Range(0, 1000),
        "context_weight": Range(0, 1000),
    }

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ConfigError(f"learner parameter {f.name}={value!r} must be finite")
        check_ranges(self)
        checks = {
            "eval_choice": self.eval_choice in ("competence", "plan", "recall", "predicted"),
            "procedure_space": self.procedure_space in ("hierarchy", "all"),
            "competence": self.competence in ("sgim", "chime"),
            "context": self.context in ("none", "start", "relative"),
            "context_weight": 0 <= self.context_weight <= 1000,
        }
        for key, ok in checks.items():
            if not ok:
                raise ConfigError(f"learner parameter {key}={getattr(self, key)!r} is out of range")
        self.interest_config()  # validates the interest map's numbers
        try:
            parse_priors(self.priors)
        except ValueError as err:
            raise ConfigError(f"learner parameter priors={self.priors!r}: {err}") from None

    def interest_config(self) -> InterestConfig:
        """The interest map's configuration taken from these parameters."""
        names = {f.name for f in dataclasses.fields(InterestConfig)}
        return InterestConfig(**{k: v for k, v in dataclasses.asdict(self).items() if k in names})


def _relative_frames(env: Environment) -> dict:
    """The contextual memory's frames for ``context=relative``: each subspace the world declares
    in :attr:`~saht.envs.base.Environment.relative_outcome_spaces`, with its box and the world's
    :meth:`~saht.envs.base.Environment.relative_outcome`."""
    spaces = getattr(env, "relative_outcome_spaces", None)
    if not spaces or type(env).relative_outcome is Environment.relative_outcome:
        raise ConfigError(
            f"learner parameter context='relative' needs a world that declares relative outcomes "
            f"(relative_outcome_spaces and relative_outcome); {type(env).__name__} declares none "
            "(docs/environments/your-own.md); context=start needs only a context"
        )
    return {name: (box, functools.partial(env.relative_outcome, name)) for name, box in spaces.items()}


class GoalSource(Protocol):
    """Chooses each episode's goal, subspace and strategy, and learns from its competence."""

    def select(self, rng: np.random.Generator) -> Selection:
        """Choose the next episode's (subspace, strategy, goal)."""

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Record the episode's competence."""


class UniformGoals:
    """Random goal babbling: a uniformly chosen subspace and a uniform goal in it, no interest."""

    def __init__(self, spaces: dict, strategy: str) -> None:
        self.spaces = dict(spaces)
        self._names = list(self.spaces)
        self.strategy = strategy

    def select(self, rng: np.random.Generator) -> Selection:
        """A uniform goal in a uniformly chosen subspace."""
        name = self._names[int(rng.integers(len(self._names)))] if len(self._names) > 1 else self._names[0]
        u = rng.random(self.spaces[name].dim)
        return Selection(name, self.strategy, self.spaces[name].denormalize(u), u, 2)

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Random goal babbling keeps no interest."""


class NoGoals:
    """Motor babbling: no goal at all, always the same goal-less strategy."""

    def __init__(self, strategy: str) -> None:
        self.strategy = strategy

    def select(self, rng: np.random.Generator) -> Selection:
        """A selection with no subspace and no goal."""
        return Selection(None, self.strategy, None, None, 0)  # type: ignore[arg-type]

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Nothing to learn without goals."""


class Learner:
    """An SGIM-SAHT learner: the episode loop configured with strategies and a goal source.

    Args:
        env: the environment.
        strategies: the strategies σ_1..σ_n it may use.
        goals: a factory ``(learner) -> GoalSource`` (e.g. an interest map over the subspaces).
        params: hyper-parameters.
        seed: the run's seed; the same seed and parameters give bit-identical runs.
        name: the learner's registered name.
    """

    #: Whether the episode step takes its fast paths (the world's batched executor, the fused
    #: look-ups); False runs the plain reference path, which gives the same bits.
    fast: ClassVar[bool] = True

    def __init__(
        self,
        env: Environment,
        strategies: Sequence[Strategy],
        goals,
        params: LearnerParams | None = None,
        seed: int = 0,
        name: str = "learner",
    ) -> None:
        self.env = env
        params = params or LearnerParams()
        if params.max_policy_length is None:
            params = dataclasses.replace(params, max_policy_length=int(env.max_policy_length))
        self.params = params
        self.seed = int(seed)
        self.name = name
        learner_seq, env_seq = np.random.SeedSequence(self.seed).spawn(2)
        self.rng = np.random.default_rng(learner_seq)
        self._env_seed = int(env_seq.generate_state(1)[0])
        self.strategies = {s.name: s for s in strategies}
        for strategy in strategies:
            strategy.bind(self)
        self.memory = EpisodicMemory(
            env.policy_space,
            env.outcome_spaces,
            self.longest_policy(),
            **self._memory_context(env),
        )
        #: The context the current episode started from (None: the memory keeps no context).
        self.start_context: np.ndarray | None = None
        self._start_ready = False
        self._prefix_contexts: list[np.ndarray] = []
        self.goals: GoalSource = goals(self)
        self.log = EpisodeLog(
            env.subspace_names,
            list(self.strategies),
            [space.dim for space in env.outcome_spaces.values()],
        )
        self.episode = 0
        self.failed_episodes = 0
        self.last_failure: str | None = None
        #: K of the run's evaluation protocol (docs/protocol.md): the most primitives one
        #: test-goal attempt may execute; None: the learner's own (:meth:`own_evaluation_budget`).
        self.eval_budget: int | None = None
        self._noise_scale = self.params.exploration_noise * env.policy_space.range
        self._needs_reset = True
        self._batched = policy_executor(env)

    def _memory_context(self, env: Environment) -> dict:
        """The memory's context arguments for the parameter ``context`` (none when ``"none"``)."""
        if self.params.context == "none":
            return {}
        space = getattr(env, "context_space", None)
        if space is None:
            raise ConfigError(
                f"learner parameter context={self.params.context!r} needs a world that declares a context "
                f"(context_space); {type(env).__name__} declares none (docs/environments/your-own.md)"
            )
        found = {"context_space": space, "context_weight": self.params.context_weight}
        if self.params.context == "relative":
            found["context_frames"] = _relative_frames(env)
        return found

    @property
    def contextual(self) -> bool:
        """Whether this learner's memory keeps contexts (parameter ``context`` on)."""
        return self.memory.contextual

    def context_of(self, env: Environment) -> np.ndarray | None:
        """The context ``env`` is in now, for a recall from there (None without context)."""
        return np.asarray(env.context(), dtype=float).copy() if self.memory.contextual else None

    def longest_policy(self) -> int:
        """The longest policy this learner may execute (procedures concatenate two policies)."""
        return self.params.max_policy_length

    def own_evaluation_budget(self) -> int:
        """The most primitives of one test-goal attempt when the run sets no K: the longest
        policy it may execute (CHIME: its ``eval_budget``)."""
        return self.longest_policy()

    def run_warnings(self) -> list[str]:
        """What the run must say about how this learner ended, one line each (the run's last
        line and ``summary.json``'s ``warnings``); none by default. CHIME says when its
        hierarchy H ended empty, i.e. when it ended as random babbling."""
        return []

    def evaluation_budget(self) -> int:
        """K, the most primitives one test-goal attempt may execute: the run's
        :attr:`eval_budget` when set, else :meth:`own_evaluation_budget`."""
        return self.eval_budget if self.eval_budget is not None else self.own_evaluation_budget()

    def procedure_part_length(self) -> int:
        """The most primitives of one part of a procedure (n_max)."""
        return self.params.max_policy_length

    # -- the loop ----------------------------------------------------------------------------
    @property
    def primitives(self) -> int:
        """Primitives executed by learning so far (every episode's, teachers' demonstrations and
        evaluation attempts not included)."""
        return self.log.primitives

    def learn(
        self, n_episodes: int | None, callbacks: Iterable[Callback] = (), primitives: int | None = None
    ) -> Learner:
        """Run episodes until ``n_episodes`` have been done in total, or, with ``primitives``,
        until the first episode boundary at or after that many primitives executed by learning
        (:attr:`primitives`), calling the callbacks."""
        if (n_episodes is None) == (primitives is None):
            raise ValueError("learn needs a budget of episodes or of primitives (one of them)")
        callbacks = list(callbacks)
        for callback in callbacks:
            callback.on_start(self)
        calls = [callback.next_call(self) for callback in callbacks]
        soonest = min(calls, default=math.inf)
        step = self.step
        while self.episode < n_episodes if primitives is None else self.primitives < primitives:
            step()
            if self.episode >= soonest:  # some callback is due: call those due, in their order
                soonest = call_due(self, callbacks, calls)
        for callback in callbacks:
            callback.on_end(self)
        return self

    def step(self) -> None:
        """One SGIM-SAHT episode: select, build, execute, store, update."""
        selection = self.goals.select(self.rng)
        if self.memory.contextual:
            try:
                self.begin_start()
            except EnvironmentFailure as failure:
                self._record_failure(
                    selection, FeatureSequence(np.empty((0, self.env.policy_space.dim))), failure
                )
                return
        sequence = self.strategies[selection.strategy].build(selection.subspace, selection.goal)
        try:
            prefix_outcomes = self.execute_sequence(sequence)
        except EnvironmentFailure as failure:
            self._record_failure(selection, sequence, failure)
            return
        if not prefix_outcomes:  # every episode acts: a budget in primitives is always spent
            raise ConfigError(
                f"strategy {selection.strategy!r} of learner {self.name!r} built a feature sequence that "
                "executed no primitive; an episode executes at least one"
            )
        if self.memory.contextual:
            self.memory.add(sequence.policy, prefix_outcomes, self.start_context, self._prefix_contexts)
        else:
            self.memory.add(sequence.policy, prefix_outcomes)
        self.after_store(selection, sequence, prefix_outcomes)
        length = len(sequence.policy)
        comp = self.competence(selection, prefix_outcomes[-1], length)
        if selection.subspace is not None:
            self.goals.update(selection, comp, length)
        self.log.append(selection, length, self.procedure_label(sequence), comp, False, prefix_outcomes[-1])
        self.episode += 1

    def execute(self, policy: np.ndarray) -> list[Outcomes]:
        """Run a complex policy primitive after primitive; return the outcomes of every prefix.

        Raises:
            EnvironmentFailure: the environment raised or returned an invalid outcome.
        """
        env = self.env
        try:
            if self._start_ready:  # begin_start reset the world already
                self._start_ready = False
            elif self._needs_reset or self.episode % env.reset_every == 0:
                env.reset(seed=self.reset_seed(self.episode))
                self._needs_reset = False
            env.begin_episode()
            if self.memory.contextual:
                return self._execute_reading_context(policy)
            if self._batched is not None and len(policy) and Learner.fast:
                return execute_batched(env, self._batched, policy)
            return [validate_outcomes(env, env.execute(primitive)) for primitive in policy]
        except EnvironmentFailure:
            raise
        except Exception as err:
            raise EnvironmentFailure(f"the environment raised {type(err).__name__}: {err}") from err

    def _execute_reading_context(self, policy: np.ndarray) -> list[Outcomes]:
        """:meth:`execute`'s primitives, reading the context each prefix leaves."""
        env, prefix = self.env, []
        self._prefix_contexts = []
        for primitive in policy:
            prefix.append(validate_outcomes(env, env.execute(primitive)))
            self._prefix_contexts.append(np.asarray(env.context(), dtype=float).copy())
        return prefix

    def begin_start(self) -> None:
        """Reset the world when due and read the context the episode starts from
        (:attr:`start_context`), before the episode's policy is built (contextual learners)."""
        env = self.env
        try:
            if self._needs_reset or self.episode % env.reset_every == 0:
                env.reset(seed=self.reset_seed(self.episode))
                self._needs_reset = False
            self.start_context = np.asarray(env.context(), dtype=float).copy()
        except Exception as err:
            raise EnvironmentFailure(f"the environment raised {type(err).__name__}: {err}") from err
        self._start_ready = True

    def execute_sequence(self, sequence: FeatureSequence) -> list[Outcomes]:
        """Execute a feature sequence l_f; return the outcomes of every prefix of its policy.

        Default: run ``sequence.policy`` open loop (:meth:`execute`). A learner that executes
        closed loop (CHIME's plans) overrides this and sets ``sequence.policy`` to the
        primitives it actually ran.
        """
        return self.execute(sequence.policy)

    def reset_seed(self, episode: int) -> int:
        """Seed of the environment reset before ``episode``: derived from the run's seed only, so
        a run resumed at a reset gives the same bits as an uninterrupted one."""
        return (self._env_seed + episode) % 2**63

    def _record_failure(
        self, selection: Selection, sequence: FeatureSequence, failure: EnvironmentFailure
    ) -> None:
        self.failed_episodes += 1
        self.last_failure = str(failure)
        self._needs_reset, self._start_ready = True, False
        self.log.append(selection, len(sequence.policy), self.procedure_label(sequence), 0.0, True)
        self.episode += 1

    # -- checkpoints -------------------------------------------------------------------------
    def state(self) -> dict:
        """The learner's whole learned state: memory, interest map, log, counters, generator."""
        goals_state = getattr(self.goals, "state", None)
        return {
            "name": self.name,
            "episode": self.episode,
            "failed_episodes": self.failed_episodes,
            "last_failure": self.last_failure,
            "needs_reset": self._needs_reset,
            "rng": self.rng.bit_generator.state,
            "memory": self.memory.state(),
            "goals": goals_state() if goals_state is not None else None,
            "log": self.log.state(),
        }

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state` into a learner built with the same configuration."""
        if state["name"] != self.name:
            raise ValueError(f"state of learner {state['name']!r} cannot load into {self.name!r}")
        self.episode = int(state["episode"])
        self.failed_episodes = int(state["failed_episodes"])
        self.last_failure = state["last_failure"]
        self._needs_reset = bool(state["needs_reset"])
        self.rng.bit_generator.state = state["rng"]
        self.memory.load_state(state["memory"])
        if state["goals"] is not None:
            self.goals.load_state(state["goals"])
        self.log.load_state(state["log"])

    # -- hooks for subclasses ------------------------------------------------------------------
    def competence(self, selection: Selection, outcomes: Outcomes, length: int) -> float:
        """competence(ω_g, ω) of the episode (NaN for goal-less episodes)."""
        if selection.subspace is None:
            return float("nan")
        space = self.env.outcome_spaces[selection.subspace]
        return competence(space, selection.goal, outcomes.get(selection.subspace), length, self.params.gamma)

    def after_store(
        self, selection: Selection, sequence: FeatureSequence, prefix_outcomes: list[Outcomes]
    ) -> None:
        """Called after an episode is stored (e.g. to store procedures). Default: nothing."""

    @staticmethod
    def procedure_label(sequence: FeatureSequence) -> str | None:
        """``"object1+object2"`` for a procedure over those subspaces, None for none."""
        return None if sequence.procedure is None else procedure_label(sequence.procedure)

    # -- helpers for strategies and evaluation -------------------------------------------------
    def perturb(self, policy: np.ndarray) -> np.ndarray:
        """Add exploration noise to every primitive of a policy, kept inside Π."""
        noisy = policy + self._noise_scale * self.rng.standard_normal(policy.shape)
        space = self.env.policy_space
        return np.minimum(np.maximum(noisy, space.low), space.high)  # np.clip's ufuncs, fewer calls

    def best_policy(
        self, subspace: str, goal: np.ndarray, context: np.ndarray | None = None
    ) -> np.ndarray | None:
        """The learner's best policy for ``goal``, without exploration noise (for evaluation),
        from ``context`` (the context it will start from: needed when :attr:`contextual`)."""
        params = self.params
        return self.memory.best_policy(
            subspace, goal, params.gamma, params.candidates, max_length=self.eval_budget, context=context
        )

    def best_policies(
        self, subspace: str, goals: np.ndarray, contexts: np.ndarray | None = None
    ) -> list[np.ndarray | None] | None:
        """:meth:`best_policy` of every row of ``goals`` in one batched look-up; None when a
        learner overrides :meth:`best_policy` (then ask it goal by goal)."""
        if type(self).best_policy is not Learner.best_policy:
            return None
        params = self.params
        return self.memory.best_policies(
            subspace, goals, params.gamma, params.candidates, max_length=self.eval_budget, contexts=contexts
        )

    # -- using what was learned (saht.load) ----------------------------------------------------
    def _goal(self, subspace: str, goal) -> np.ndarray:
        space = self.env.outcome_spaces.get(subspace)
        if space is None:
            known = ", ".join(self.env.outcome_spaces)
            raise ConfigError(f"unknown outcome subspace {subspace!r}; known: {known}")
        point = np.asarray(goal, dtype=float)
        if point.shape != (space.dim,) or not np.isfinite(point).all():
            raise ConfigError(f"a goal of {subspace!r} is {space.dim} finite numbers, got {goal!r}")
        return point

    def policy_for(self, subspace: str, goal) -> np.ndarray | None:
        """The best complex policy for ``goal`` in ``subspace``, without exploration noise, as an
        ``(n, primitive dim)`` array; None if the learner knows none. For closed-loop learners
        (CHIME, ``saht``): the primitives their :meth:`reach` runs from the environment's reset
        state (``reset(seed=0)``), planned in a private copy of the environment.

        Raises:
            ConfigError: an unknown subspace or a goal of the wrong size.
        """
        point = self._goal(subspace, goal)
        if not self.memory.contextual or hasattr(self, "attempt"):
            return self.best_policy(subspace, point)
        self.env.reset(seed=0)
        self._needs_reset = True
        return self.best_policy(subspace, point, self.context_of(self.env))

    def reach(self, subspace: str, goal, env: Environment | None = None, seed: int = 0) -> np.ndarray | None:
        """Try to reach ``goal`` in ``subspace`` as evaluation does: ``env.reset(seed=seed)``, then
        the best policy open loop (memory-based learners) or the closed-loop attempt (CHIME,
        ``saht``), without noise and without learning.

        Args:
            subspace: the outcome subspace of the goal.
            goal: the goal.
            env: the environment to act on (default: the learner's own, which is then reset
                before the next learning episode).
            seed: the reset's seed (the evaluation of test goal ``i`` uses its base seed + ``i``,
                see :meth:`saht.runs.api.LoadedRun.goal_seed`).

        Returns:
            The outcome reached in ``subspace``, or None when none was (no policy, the subspace
            absent from the outcomes, or not a valid point of it).

        Raises:
            ConfigError: an unknown subspace or a goal of the wrong size.
            EnvironmentFailure: the environment raised.
        """
        from saht.envs.checker import checked_outcome

        point = self._goal(subspace, goal)
        if env is None:
            env, self._needs_reset = self.env, True
        try:
            if hasattr(self, "attempt"):
                env.reset(seed=seed)
                env.begin_episode()
                outcomes = self.attempt(env, subspace, point) or {}
            else:
                if self.memory.contextual:
                    env.reset(seed=seed)
                policy = self.best_policy(subspace, point, self.context_of(env))
                if policy is None or len(policy) == 0:
                    return None
                env.reset(seed=seed)
                env.begin_episode()
                outcomes = {}
                for primitive in policy:
                    outcomes = env.execute(primitive)
        except Exception as err:
            raise EnvironmentFailure(f"the environment raised {type(err).__name__}: {err}") from err
        reached = outcomes.get(subspace) if isinstance(outcomes, dict) else None
        if reached is None:
            return None
        try:
            return checked_outcome(env, subspace, reached)
        except EnvironmentFailure:
            return None
