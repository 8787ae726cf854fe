"""Modular goal exploration (Forestier & Oudeyer 2016; Forestier, Mollard & Oudeyer, JMLR 2022):
``amb``, ``rmb``, ``sgs``, ``fc`` and the flat ``frgb`` (docs/modular.md).

One *module* per outcome subspace Ω_i: its goals are drawn uniformly in Ω_i and its inverse model
is the nearest neighbour of the goal among the outcomes reached in Ω_i, whose policy is executed
with Gaussian exploration noise. The learners differ only in how the module of an episode is
chosen:

- ``amb`` (active model babbling): in proportion to each module's interest, the absolute value of
  its mean competence progress over its recent goals, with probability 1 − ``random_module``, and
  uniformly otherwise;
- ``rmb`` (random model babbling): uniformly;
- ``sgs`` (single goal space): always the module ``goal_space``;
- ``fc`` (fixed curriculum): the modules the world's ``dependencies`` connect to its policy space,
  in the order of their depth in that graph, each for an equal share of the budget;
- ``frgb`` (flat random goal babbling): no modules; goals uniform in the concatenation of every
  subspace, the inverse model a nearest neighbour in that concatenated space.

Every one of them starts with ``bootstrap`` random movements and makes a random movement instead
of a goal-directed one with probability ``motor_babbling``. With the loop's ``context="start"``
every inverse model is a nearest neighbour in the joint (outcome, start context) space from the
context the episode starts from (docs/design.md, "Contextual memory"), the world's relative
subspaces in the start's frame with ``context="relative"``; the modules' progress stays one of
goals only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from saht.core.errors import ConfigError
from saht.core.interest import Selection
from saht.core.memory import GrowingArray, NearestNeighbourIndex
from saht.core.ranges import Range, check_ranges
from saht.envs.base import Environment, Outcomes
from saht.learners.base import Learner, LearnerParams
from saht.learners.registry import LearnerSpec, register_learner
from saht.learners.strategies.base import FeatureSequence, Strategy
from saht.learners.strategies.policy import RandomPolicyExploration, random_policy

__all__ = [
    "ModularParams",
    "ModuleProgress",
    "ModuleGoals",
    "ModularLearner",
    "InverseModelExploration",
    "FlatGoals",
    "FlatInverseModelExploration",
    "FlatLearner",
    "curriculum_modules",
]

MODULAR_PARAMETERS = ("max_policy_length", "exploration_noise", "context", "context_weight")
CHOICES = ("active", "random", "single", "curriculum")


@dataclass(frozen=True)
class ModularParams:
    """The modular learners' own numbers (the papers' where they state them).

    Attributes:
        random_module: probability that ``amb`` chooses its module uniformly instead of in
            proportion to the modules' interests (the papers: 0.2).
        motor_babbling: probability of a random movement instead of a goal-directed one.
        bootstrap: the first episodes, random movements (the inverse models need data).
        progress_window: a module's progress is a running mean of its episodes' competence
            progress with rate 1/``progress_window`` (about its last that many goals).
        goal_space: ``sgs``'s module; empty: the world's deepest subspace in its
            ``dependencies`` (its last subspace when it declares none).
    """

    random_module: float = 0.2
    motor_babbling: float = 0.1
    bootstrap: int = 100
    progress_window: int = 20
    goal_space: str = ""

    #: The range of every numeric parameter (:mod:`saht.core.ranges`), checked before a run.
    RANGES: ClassVar[dict[str, Range]] = {
        "random_module": Range(0, 1),
        "motor_babbling": Range(0, 1),
        "bootstrap": Range(0, 10_000_000),
        "progress_window": Range(1, 1_000_000),
    }

    def __post_init__(self) -> None:
        check_ranges(self)


class ModuleProgress:
    """One module's record of its goals and what they reached, and its learning progress.

    An episode's competence is −d(ω_g, ω), the normalised distance from the goal to the outcome
    reached (divided by √dim). Its progress compares it with what the module knew before: the
    competence, for the same goal, of the outcome reached for the nearest earlier goal; 0 for
    the module's first goal. The module's progress is a running mean of these, updated with rate
    1/``window``; its interest is the absolute value of that mean (an outcome that never
    changes, a static object, has progress 0 whatever the goal; a random one, progress of mean 0).
    """

    def __init__(self, dim: int, window: int) -> None:
        self.window = int(window)
        self.goals = GrowingArray((dim,))
        self.reached = GrowingArray((dim,))
        self.mean_progress = 0.0

    def __len__(self) -> int:
        return len(self.goals)

    def add(self, goal: np.ndarray, reached: np.ndarray) -> float:
        """Record a goal and the outcome reached (both normalised); return the episode's progress."""
        progress = 0.0
        if len(self):
            diff = self.goals.data - goal
            nearest = int(np.argmin(np.add.reduce(diff * diff, axis=1)))  # the first on ties
            progress = _competence(goal, reached) - _competence(goal, self.reached.data[nearest])
        self.goals.append(goal)
        self.reached.append(reached)
        self.mean_progress += (progress - self.mean_progress) / self.window
        return progress

    @property
    def interest(self) -> float:
        """|running mean of the competence progress|."""
        return abs(self.mean_progress)

    def state(self) -> dict:
        """The records, for checkpoints."""
        return {"goals": self.goals.state(), "reached": self.reached.state(), "mean": self.mean_progress}

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`."""
        self.goals.load_state(state["goals"])
        self.reached.load_state(state["reached"])
        self.mean_progress = float(state["mean"])


def _competence(goal: np.ndarray, reached: np.ndarray) -> float:
    """−‖ω_g − ω‖ / √dim in normalised units, the squares summed in index order."""
    diff = goal - reached
    return -math.sqrt(float(np.add.reduce(diff * diff))) / math.sqrt(len(goal))


def _babbling(learner: Learner, options: ModularParams, rng: np.random.Generator) -> bool:
    """Whether this episode is a random movement: during the bootstrap, else with probability
    ``motor_babbling`` (one draw every episode, so the draws line up across learners)."""
    draw = rng.random()
    return learner.episode < options.bootstrap or draw < options.motor_babbling


RANDOM_MOVEMENT = Selection(None, "random", None, None, 0)  # type: ignore[arg-type]


class ModuleGoals:
    """The modular learners' goal source: picks a module (see ``choice``), then a goal uniform in
    its subspace, for the inverse-model strategy.

    Args:
        learner: the learner (its environment, episode and primitive counters, budget).
        choice: ``"active"`` (amb), ``"random"`` (rmb), ``"single"`` (sgs), ``"curriculum"`` (fc).
        modules: the modules' subspaces (``single``: one; ``curriculum``: in the curriculum's order).
        options: the modular numbers.
    """

    def __init__(self, learner: Learner, choice: str, modules: list[str], options: ModularParams) -> None:
        if choice not in CHOICES:
            raise ValueError(f"module choice must be one of {CHOICES}, got {choice!r}")
        self.learner = learner
        self.choice = choice
        self.modules = list(modules)
        self.options = options
        spaces = learner.env.outcome_spaces
        self.progress = {m: ModuleProgress(spaces[m].dim, options.progress_window) for m in self.modules}

    def interests(self) -> np.ndarray:
        """Every module's interest, in module order."""
        return np.array([self.progress[m].interest for m in self.modules])

    def select(self, rng: np.random.Generator) -> Selection:
        """A random movement (bootstrap, motor babbling) or (module, inverse model, goal)."""
        if _babbling(self.learner, self.options, rng):
            return RANDOM_MOVEMENT
        module, mode = self._module(rng)
        space = self.learner.env.outcome_spaces[module]
        u = rng.random(space.dim)
        return Selection(module, "inverse", space.denormalize(u), u, mode)

    def _module(self, rng: np.random.Generator) -> tuple[str, int]:
        """The episode's module and the selection mode logged (1: by interest, 2: at random,
        3: fixed by the learner)."""
        if self.choice == "single":
            return self.modules[0], 3
        if self.choice == "curriculum":
            return self.modules[self._stage()], 3
        draw = rng.random()
        n = len(self.modules)
        if self.choice == "active" and draw >= self.options.random_module:
            interests = self.interests()
            total = float(np.add.reduce(interests))
            if total > 0.0:
                cumulative = np.cumsum(interests / total)
                index = int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right"))
                return self.modules[min(index, n - 1)], 1
        return self.modules[int(rng.integers(n))], 2

    def _stage(self) -> int:
        """The curriculum's module now: the budget split in equal shares, in module order."""
        used, budget = self.learner.budget_used()
        if budget is None or budget <= 0:
            return 0
        return min(len(self.modules) - 1, int(used * len(self.modules) // budget))

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Record the goal and the outcome reached in its module (an episode whose outcome did
        not happen in the module's subspace is not recorded)."""
        module = selection.subspace
        reached = self.learner.last_outcomes.get(module)
        if module in self.progress and reached is not None:
            space = self.learner.env.outcome_spaces[module]
            self.progress[module].add(selection.goal_normalized, space.normalize(reached))

    def state(self) -> dict:
        """Every module's records."""
        return {m: p.state() for m, p in self.progress.items()}

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`."""
        for m, p in self.progress.items():
            p.load_state(state[m])


class InverseModelExploration(Strategy):
    """A module's goal-directed exploration: the policy of the outcome nearest the goal in the
    module's subspace (its nearest-neighbour inverse model), with Gaussian noise of σ =
    ``exploration_noise`` of each primitive dimension's range; random when the module has no
    outcome yet. With the learner's ``context`` on, nearest in the joint (outcome, start
    context) space from the context the episode starts from."""

    name = "inverse"

    def build(self, subspace: str | None, goal: np.ndarray | None) -> FeatureSequence:
        """The perturbed policy of the nearest known outcome."""
        learner = self.learner
        memory = learner.memory
        _, idx = memory.nearest(subspace, goal, 1, learner.start_context)
        if len(idx) == 0:
            return FeatureSequence(random_policy(learner, learner.params.max_policy_length))
        policy = memory.point_policy(memory.nearest_point(subspace, int(idx[0])))
        return FeatureSequence(learner.perturb(policy))


class ModularLearner(Learner):
    """The episode loop with modules: records the budget it was given, for ``fc``'s curriculum."""

    def __init__(self, env: Environment, goals, params: LearnerParams, seed: int, name: str) -> None:
        self._budget: tuple[int, str] | None = None
        self.last_outcomes: Outcomes = {}
        super().__init__(
            env, [InverseModelExploration(), RandomPolicyExploration()], goals, params, seed, name
        )

    def learn(self, n_episodes, callbacks=(), primitives=None):
        """:meth:`Learner.learn`, remembering the budget (``fc``'s shares are of the whole run's
        budget: a resumed run is given the same one)."""
        if primitives is not None:
            self._budget = (int(primitives), "primitives")
        elif n_episodes is not None:
            self._budget = (int(n_episodes), "episodes")
        return super().learn(n_episodes, callbacks, primitives)

    def after_store(
        self, selection: Selection, sequence: FeatureSequence, prefix_outcomes: list[Outcomes]
    ) -> None:
        """Keep what the episode reached for its module's progress."""
        self.last_outcomes = prefix_outcomes[-1]

    def budget_used(self) -> tuple[int, int | None]:
        """(spent, total) of the budget of the current :meth:`learn` call, in its unit."""
        if self._budget is None:
            return self.episode, None
        total, unit = self._budget
        return (self.primitives if unit == "primitives" else self.episode), total


# -- flat random goal babbling ------------------------------------------------------------------
class FlatGoals:
    """``frgb``'s goal source: a goal uniform in the concatenation of every subspace (kept in
    :attr:`current` for the flat strategy; the episode logs no subspace and no goal)."""

    def __init__(self, learner: Learner, options: ModularParams) -> None:
        self.learner = learner
        self.options = options
        self.dim = sum(space.dim for space in learner.env.outcome_spaces.values())
        self.current: np.ndarray | None = None

    def select(self, rng: np.random.Generator) -> Selection:
        """A random movement, or a flat goal (normalised) for the flat inverse model."""
        if _babbling(self.learner, self.options, rng):
            return RANDOM_MOVEMENT
        self.current = rng.random(self.dim)
        return Selection(None, "flat", None, None, 2)  # type: ignore[arg-type]

    def update(self, selection: Selection, competence: float, policy_length: int) -> None:
        """Flat goal babbling keeps no interest."""


class FlatInverseModelExploration(Strategy):
    """The nearest neighbour of the flat goal among the concatenated normalised outcomes, its
    policy perturbed as a module's (with the learner's ``context`` on, nearest in the joint
    (concatenated outcome, start context) space from the context the episode starts from)."""

    name = "flat"

    def build(self, subspace: str | None, goal: np.ndarray | None) -> FeatureSequence:
        """The perturbed policy of the nearest concatenated outcome."""
        learner = self.learner
        _, idx = learner.flat_index.query(learner.flat_query(learner.goals.current), 1)
        if len(idx) == 0:
            return FeatureSequence(random_policy(learner, learner.params.max_policy_length))
        point = int(learner.flat_points.data[int(idx[0])])
        return FeatureSequence(learner.perturb(learner.memory.point_policy(point)))


class FlatLearner(Learner):
    """``frgb``: the episode loop with a nearest-neighbour index over the concatenation of every
    subspace's normalised outcome (an outcome that did not happen counts as its subspace's centre).

    With ``context="start"`` the index is over the joint coordinates ``(ω_n/√D, w·c_n/√d_c)`` of
    the concatenated outcome ω_n (dimension D) and the normalised start context c_n: the joint
    distance of the contextual memory (docs/design.md), over the concatenated space; with
    ``context="relative"`` the world's relative subspaces enter ω_n (and the goal) in the frame of
    the start context, normalised in their relative boxes."""

    def __init__(self, env: Environment, options: ModularParams, params: LearnerParams, seed: int) -> None:
        spaces = env.outcome_spaces
        self.flat_dim = sum(space.dim for space in spaces.values())
        super().__init__(
            env,
            [FlatInverseModelExploration(), RandomPolicyExploration()],
            lambda learner: FlatGoals(learner, options),
            params,
            seed,
            name="frgb",
        )
        context_dim = self.memory.context_space.dim if self.contextual else 0
        self.flat_index = NearestNeighbourIndex(self.flat_dim + context_dim)
        self.flat_points = GrowingArray((), dtype=np.int64)

    def _joint(self, flat: np.ndarray) -> np.ndarray:
        """The joint (concatenated outcome, start context) coordinates of ``flat`` (normalised)
        from the episode's start context; ``flat`` itself without context."""
        if not self.contextual:
            return flat
        space = self.memory.context_space
        context = (self.start_context - space.low) / space.range
        scale = self.params.context_weight / math.sqrt(space.dim)
        return np.concatenate([flat / math.sqrt(self.flat_dim), scale * context])

    def _relative(self) -> dict:
        """The subspaces looked up in the start's frame (``context=relative``): their boxes."""
        if self.params.context != "relative":
            return {}
        return dict(self.env.relative_outcome_spaces)

    def _in_frame(self, name: str, outcome: np.ndarray) -> np.ndarray:
        """``outcome`` of ``name`` (raw) in the start context's frame, normalised in its box."""
        box = self.env.relative_outcome_spaces[name]
        return box.normalize(self.env.relative_outcome(name, outcome, self.start_context))

    def flat_query(self, goal: np.ndarray) -> np.ndarray:
        """The index coordinates of a flat goal (normalised) from the current start context
        (with ``context=relative``, its relative subspaces' parts in the start's frame)."""
        relative = self._relative()
        if relative:
            parts, at = [], 0
            for name, space in self.env.outcome_spaces.items():
                part = goal[at : at + space.dim]
                parts.append(self._in_frame(name, space.denormalize(part)) if name in relative else part)
                at += space.dim
            goal = np.concatenate(parts)
        return self._joint(goal)

    def flatten(self, outcomes: Outcomes) -> np.ndarray:
        """The concatenated normalised outcome (absent subspaces at their centre; with
        ``context=relative``, the relative subspaces in the start's frame)."""
        relative = self._relative()
        parts = [
            (self._in_frame(name, outcomes[name]) if name in relative else space.normalize(outcomes[name]))
            if name in outcomes
            else np.full(space.dim, 0.5)
            for name, space in self.env.outcome_spaces.items()
        ]
        return np.concatenate(parts)

    def after_store(
        self, selection: Selection, sequence: FeatureSequence, prefix_outcomes: list[Outcomes]
    ) -> None:
        """Index the concatenated outcome of every prefix just stored."""
        first = self.memory.n_points - len(prefix_outcomes)
        for k, outcomes in enumerate(prefix_outcomes):
            self.flat_index.add(self._joint(self.flatten(outcomes)))
            self.flat_points.append(first + k)

    def state(self) -> dict:
        """The base learner's state plus the flat index."""
        return {
            **super().state(),
            "flat_index": self.flat_index.state(),
            "flat_points": self.flat_points.state(),
        }

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`."""
        super().load_state(state)
        self.flat_index.load_state(state["flat_index"])
        self.flat_points.load_state(state["flat_points"])


# -- which modules -------------------------------------------------------------------------------
def _depths(env: Environment) -> dict[str, int]:
    """Each subspace's depth in the world's dependency graph counted from its policy space (1:
    it depends on the policy space directly; else one more than its deepest parent that has a
    depth); subspaces that nothing done by the policy reaches are left out. A longest-path
    relaxation, stopped after as many rounds as there are subspaces (a cycle cannot loop)."""
    deps = env.dependencies or {}
    policy = env.policy_space.name
    depths: dict[str, int] = {}
    for _ in range(len(env.outcome_spaces)):
        for name in env.outcome_spaces:
            parents = [0 if p == policy else depths.get(p) for p in deps.get(name, ())]
            known = [d for d in parents if d is not None]
            if known:
                depths[name] = min(1 + max(known), len(env.outcome_spaces))
    return depths


def curriculum_modules(env: Environment) -> list[str]:
    """``fc``'s curriculum: the subspaces the world's ``dependencies`` connect to its policy
    space, by depth then declaration order.

    Raises:
        ConfigError: the world declares no dependencies, or none reaches its policy space.
    """
    if not env.dependencies:
        raise ConfigError(
            f"learner 'fc' needs a world that declares its dependencies (Environment.dependencies); "
            f"{type(env).__name__} declares none"
        )
    depths = _depths(env)
    if not depths:
        raise ConfigError(
            f"learner 'fc': no subspace of {type(env).__name__} depends on its policy space "
            f"{env.policy_space.name!r} in its dependencies"
        )
    order = list(env.outcome_spaces)
    return sorted(depths, key=lambda name: (depths[name], order.index(name)))


def single_module(env: Environment, options: ModularParams) -> str:
    """``sgs``'s module: ``goal_space``, or the deepest subspace of the dependencies (ties: the
    last declared; the last subspace when none is declared)."""
    names = list(env.outcome_spaces)
    if options.goal_space:
        if options.goal_space not in env.outcome_spaces:
            raise ConfigError(
                f"learner parameter goal_space={options.goal_space!r} is not a subspace of "
                f"{type(env).__name__}; valid: {', '.join(names)}"
            )
        return options.goal_space
    depths = _depths(env) if env.dependencies else {}
    if not depths:
        return names[-1]
    deepest = max(depths.values())
    return [name for name in names if depths.get(name) == deepest][-1]


def _build(choice: str, name: str):
    def build(env: Environment, params: LearnerParams, seed: int, options: ModularParams) -> Learner:
        if options.goal_space and choice != "single":
            raise ConfigError(
                f"learner parameter goal_space is sgs's; learner {name!r} has a module per subspace"
            )
        if choice == "curriculum":
            modules = curriculum_modules(env)
        elif choice == "single":
            modules = [single_module(env, options)]
        else:
            modules = list(env.outcome_spaces)
        return ModularLearner(
            env, lambda learner: ModuleGoals(learner, choice, modules, options), params, seed, name
        )

    build.__doc__ = f"``{name}`` on ``env`` (module choice {choice!r})."
    return build


def build_frgb(env: Environment, params: LearnerParams, seed: int, options: ModularParams) -> Learner:
    """``frgb`` on ``env``."""
    if options.goal_space:
        raise ConfigError("learner parameter goal_space is sgs's; learner 'frgb' has no modules")
    return FlatLearner(env, options, params, seed)


_DESCRIPTIONS = {
    "amb": ("active", "active model babbling: a module per subspace, chosen by absolute competence progress"),
    "rmb": ("random", "random model babbling: a module per subspace, chosen uniformly"),
    "sgs": ("single", "single goal space: one module, named by goal_space"),
    "fc": (
        "curriculum",
        "fixed curriculum: the modules in the order of the world's dependencies, equal shares",
    ),
}
for _name, (_choice, _text) in _DESCRIPTIONS.items():
    register_learner(
        LearnerSpec(
            _name,
            _build(_choice, _name),
            _text,
            parameters=MODULAR_PARAMETERS,
            requires=("dependencies",) if _choice == "curriculum" else (),
            options=ModularParams,
        )
    )
register_learner(
    LearnerSpec(
        "frgb",
        build_frgb,
        "flat random goal babbling: goals uniform in the concatenated outcome space, one inverse model",
        parameters=MODULAR_PARAMETERS,
        options=ModularParams,
    )
)
