"""The environment contract of saht: what a robot's world accepts and what it produces.

An environment exposes a primitive policy space Π (``policy_space``), named outcome subspaces Ω_i
(``outcome_spaces``), ``reset(seed=...)`` and ``execute(primitive)``. A complex policy π ∈ Π^n runs
primitive after primitive without reset, and after each primitive ``execute`` returns the outcomes
reached by the prefix executed so far in this episode: a dict from subspace name to a point of that
subspace. An outcome that did not happen is absent from the dict (docs/algorithms.md §1-2).

Some learners need more of a world, stated as small capabilities checked before the first
episode (``docs/environments/your-own.md``): *teachers* (:class:`TeachingEnvironment`: the
world's own solver demonstrates, for SGIM-ACTS and SGIM-PB) and *observe* (an
:meth:`Environment.observe` giving the current value of every outcome subspace, for CHIME), and
*context* (:attr:`Environment.context_space` and :meth:`Environment.context`: the part of the
world's state that an episode starts from and that changes what a policy does, seen by every
learner whose parameter ``context`` is on). And one for pictures: *draw*
(:meth:`Environment.draw`, the world's current state on matplotlib axes,
for ``saht render``).
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from typing import Any, Protocol, runtime_checkable

import numpy as np

from saht.core.errors import EnvironmentFailure
from saht.core.spaces import Box

__all__ = [
    "CAPABILITIES",
    "CONTRACT_DOC",
    "Environment",
    "Outcomes",
    "TeachingEnvironment",
    "missing_members",
]

Outcomes = dict[str, np.ndarray]

CONTRACT_DOC = "docs/environments/your-own.md"
"""Where the environment contract and its capabilities are documented."""


class Environment(ABC):
    """Base class of every environment: subclass it and implement four members.

    Subclasses set ``policy_space`` (a :class:`~saht.core.spaces.Box`, the primitive space Π) and
    ``outcome_spaces`` (an ordered dict name → Box, the subspaces Ω_i) in ``__init__``, and
    implement :meth:`reset`, :meth:`execute` and :meth:`test_goals`. Constructor arguments are
    hyper-parameters stored under the same attribute names, so :meth:`get_config` can dump them.

    Attributes:
        reset_every: the learner resets the world every this many episodes (1: every episode;
            CHIME's playground: 10). Between resets, each episode starts where the last ended.
        max_policy_length: n_max that learners use here unless told otherwise (1: primitives
            only; the YuMi table: 4).
        deterministic: True when ``reset(seed=s)`` followed by the same primitives always gives
            the same outcomes (every built-in environment). The evaluation then reuses a test
            goal's outcome while the learner's best policy for it stays the same, instead of
            running it again. Default False: every test goal is run at every evaluation.
        dependencies: the world's true dependency graph, optional (None: not declared): for
            each outcome subspace, the spaces it directly depends on, outcome subspaces or the
            policy space by its name (playground: ``{"robot": ("wheels",), "object1":
            ("robot",), ...}``); a subspace nothing can influence maps to ``()``. CHIME's and
            ``saht``'s hierarchy H is scored against it (``hierarchy.csv``).
        context_space: the context, optional (None: not declared): a Box of the state an episode
            starts from that changes what a policy does (playground: the robot's position and
            heading and both objects' positions), read by :meth:`context`. Learners with
            ``context`` on store each prefix with the context its episode started from and look
            up policies near the current one (:mod:`saht.core.memory`).
        relative_outcome_spaces: optional (None: none): the outcome subspaces this world can
            express in the frame of a context (:meth:`relative_outcome`), each with the Box of
            its relative values (playground: robot and object positions in the robot's start
            frame). Learners with ``context=relative`` look these subspaces up relative to the
            start context, so that what was learnt from one start serves another.
    """

    policy_space: Box
    outcome_spaces: dict[str, Box]
    reset_every: int = 1
    max_policy_length: int = 1
    deterministic: bool = False
    dependencies: dict[str, tuple[str, ...]] | None = None
    context_space: Box | None = None
    relative_outcome_spaces: dict[str, Box] | None = None

    @abstractmethod
    def reset(self, seed: int | None = None) -> None:
        """Put the world in its start state; reseed its random generator when ``seed`` is given."""

    @abstractmethod
    def execute(self, primitive: np.ndarray) -> Outcomes:
        """Run one primitive π_θ from the current state.

        Returns:
            The outcomes of the policy prefix executed since the episode began (see
            :meth:`begin_episode`), by subspace name; absent outcomes are left out.
        """

    @abstractmethod
    def test_goals(self) -> dict[str, np.ndarray]:
        """The fixed evaluation test sets: test-set name → ``(n_goals, dim)`` goals (docs/algorithms.md §8).

        A test set's name is its subspace's name unless :meth:`test_set_subspace` says otherwise.

        It must not depend on the run's seed: every learner and seed is judged on the same goals.
        """

    def test_set_subspace(self, test_set: str) -> str:
        """The outcome subspace a test set's goals live in (default: the set's own name).

        Lets an environment define several test sets in one subspace, e.g. playground's
        ``robot-behind-obstacle`` goals in subspace ``robot``.
        """
        return test_set

    def begin_episode(self) -> None:  # noqa: B027 (an optional hook, empty on purpose)
        """Mark the start of an episode (outcomes are measured from here). Default: nothing."""

    def observe(self) -> Outcomes:
        """Current value of every observable (used as the planning root by CHIME).

        Environments that support model-based planning override this.
        """
        raise NotImplementedError(f"{type(self).__name__} does not expose its state")

    def context(self) -> np.ndarray:
        """The current value of the context, a point of :attr:`context_space` (declared worlds only).

        Read by the learner after the episode's reset (the context the episode starts from) and
        after each primitive (the context a prefix leaves, for a procedure's second part); it
        must not draw from the world's random generator (reading it changes nothing).
        """
        raise NotImplementedError(f"{type(self).__name__} declares no context")

    def relative_outcome(self, subspace: str, outcome: np.ndarray, context: np.ndarray) -> np.ndarray:
        """``outcome`` of ``subspace`` expressed in the frame of ``context`` (declared in
        :attr:`relative_outcome_spaces` only), e.g. a position relative to where the robot started,
        in the robot's heading.

        A pure function of its arguments (it reads nothing of the world's state): ``outcome`` is
        ``(..., d)`` raw outcomes and ``context`` ``(..., d_c)`` raw contexts, broadcast against
        each other; it returns ``(..., d)``.
        """
        raise NotImplementedError(f"{type(self).__name__} declares no relative outcomes")

    def draw(self, ax, subspace: str, goal: np.ndarray) -> None:
        """Draw the world's current state on the matplotlib axes ``ax`` (``saht render``, optional).

        ``saht render`` calls it after the reset and after every primitive of one attempt at
        ``goal`` (a point of outcome subspace ``subspace``, in raw units), and makes one GIF frame
        of each drawing; it adds the title (learner, goal, primitive, final error) itself. Mark the
        goal where it lives when you can. A world with its own renderer returning an RGB array
        draws it with ``ax.imshow(image)`` (the ``gym:`` adapter does so with Gymnasium's
        ``rgb_array``). Environments without it are refused by ``saht render`` in one line.
        """
        raise NotImplementedError(f"{type(self).__name__} has no draw(ax, subspace, goal) method")

    def get_config(self) -> dict[str, Any]:
        """The constructor's hyper-parameters, JSON-ready: each argument of ``__init__`` read
        from the attribute of the same name, so that ``type(env)(**env.get_config())`` rebuilds
        this world (CHIME's replay copy, ``saht render``, the run's evaluation environment).

        Raises:
            EnvironmentFailure: a constructor argument is stored under no attribute of its name
                (override ``get_config`` or store it as ``self.NAME``): a copy would silently
                get its default.
        """
        params = inspect.signature(type(self).__init__).parameters
        config: dict[str, Any] = {}
        for name, param in params.items():
            if name == "self" or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
                continue
            if not hasattr(self, name):
                raise EnvironmentFailure(
                    f"{type(self).__name__}.get_config() cannot find constructor parameter {name!r}: "
                    f"store it as self.{name} or override get_config() (the contract: {CONTRACT_DOC})"
                )
            value = getattr(self, name)
            config[name] = value.tolist() if isinstance(value, np.ndarray) else value
        return config

    @property
    def subspace_names(self) -> list[str]:
        """Names of the outcome subspaces, in order."""
        return list(self.outcome_spaces)


@runtime_checkable
class TeachingEnvironment(Protocol):
    """An environment with teachers (docs/algorithms.md §4): its own solver demonstrates how to reach goals.

    Attributes:
        teacher_subspaces: ``{"policy": (...), "procedure": (...)}``, the subspaces that have a
            policy teacher and a procedural teacher (either may be empty).
    """

    teacher_subspaces: dict[str, tuple[str, ...]]

    def policy_demonstrations(self, subspace: str, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Up to ``n`` pairs (complex policy ``(k, N)``, the outcome it reaches from the reset
        state), drawn only from ``numpy.random.default_rng(seed)``."""

    def procedure_demonstrations(self, subspace: str, n: int, seed: int) -> list[tuple[tuple, np.ndarray]]:
        """Up to ``n`` pairs (procedure ((Ω_a, ω_a), (Ω_b, ω_b)), the outcome running it reaches),
        drawn only from ``numpy.random.default_rng(seed)``."""


CAPABILITIES: dict[str, tuple[str, ...]] = {
    "teachers": ("teacher_subspaces", "policy_demonstrations", "procedure_demonstrations"),
    "observe": ("observe",),
    "context": ("context_space", "context"),
    "relative": ("context_space", "context", "relative_outcome_spaces", "relative_outcome"),
    "draw": ("draw",),
}
"""What each capability a learner may require consists of: members the environment must have."""


def missing_members(env: Environment, capability: str) -> list[str]:
    """The members of ``capability`` (see :data:`CAPABILITIES`) that ``env`` lacks.

    ``observe``, ``context`` and ``draw`` count only when overridden (the base class's raise), and
    ``context_space`` only when not None. An unknown capability is read as the name of one attribute.
    """
    members = CAPABILITIES.get(capability, (capability,))
    missing = []
    for member in members:
        if member in ("observe", "context", "draw", "relative_outcome"):
            if getattr(type(env), member, None) is getattr(Environment, member):
                missing.append(member)
        elif member in ("context_space", "relative_outcome_spaces"):
            if getattr(env, member, None) is None:
                missing.append(member)
        elif not hasattr(type(env), member) and not hasattr(env, member):
            missing.append(member)
    return missing
