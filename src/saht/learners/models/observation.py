"""What CHIME perceives: the observables o ∈ O and the log of primitive transitions.

The environment's :meth:`~saht.envs.base.Environment.observe` gives the current value of every
outcome subspace (robot, object positions, reward). The robot's heading is hidden state that makes
M(robot → wheels) ambiguous (the same wheels move the robot in different directions), so
:class:`Observer` adds proprioceptive *context-only* observables read from the environment's
public state: ``heading`` = (cos θ, sin θ) when the environment has a ``robot_heading``
attribute. Context-only observables may be a model's context, never its outcome or feature.

The learner records the observables before and after every primitive it executes
(:class:`TransitionLog`); models are views of this log. A transition in which a space moved much
less than its model predicted is a *failed move* (an obstacle stopped it): it is marked, left out
of the models' data and remembered as an obstacle by the planner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from saht.envs.base import Environment, Outcomes
from saht.core.memory import GrowingArray
from saht.learners.models.restore import check_keys, load_rows
from saht.core.spaces import Box

__all__ = ["Observer", "TransitionLog", "HEADING"]

HEADING = Box("heading", [-1.0, -1.0], [1.0, 1.0], ("cos", "sin"))
"""The robot's heading θ as (cos θ, sin θ): a context-only observable."""


class Observer:
    """CHIME's senses: the environment's observables plus context-only proprioception.

    Args:
        env: the environment the learner acts in (evaluation environments of the same type
            are observed the same way).
        heading: add ``heading`` when the environment has ``robot_heading`` (CHIME's prior
            ``heading``, :mod:`saht.learners.models.priors`); False: only the outcome subspaces.

    Attributes:
        spaces: every observable space by name: the outcome subspaces, then context-only ones.
        context_only: names of the observables that are only ever contexts (``heading``).
    """

    def __init__(self, env: Environment, heading: bool = True) -> None:
        self.spaces: dict[str, Box] = dict(env.outcome_spaces)
        self.context_only: tuple[str, ...] = ()
        if heading and hasattr(env, "robot_heading"):
            self.spaces[HEADING.name] = HEADING
            self.context_only = (HEADING.name,)
        for name, box in (getattr(env, "context_observables", None) or {}).items():
            self.spaces[name] = box  # the world's own context-only observables, read by observe()
            self.context_only += (name,)

    def __call__(self, env: Environment) -> Outcomes:
        """The current value of every observable of ``env``.

        Raises:
            ValueError: ``observe()`` left out an outcome subspace (it must give every one; the
                learner records the episode as failed, see ``docs/environments/your-own.md``).
        """
        state = dict(env.observe())
        absent = [name for name in env.outcome_spaces if name not in state]
        if absent:
            raise ValueError(f"observe() gave no {', '.join(absent)}: it must give every outcome subspace")
        if HEADING.name in self.context_only:
            heading = float(env.robot_heading)
            state[HEADING.name] = np.array([math.cos(heading), math.sin(heading)])
        return state

    def normalise(self, state: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """A state in each space's normalised coordinates."""
        return {
            name: self.spaces[name].normalize(value) for name, value in state.items() if name in self.spaces
        }


class TransitionLog:
    """Every executed primitive with the observables just before and just after it.

    All values are stored normalised ([0, 1] per dimension of their space). A space *changed*
    in a transition when some coordinate moved by more than ``change_threshold``.

    Args:
        spaces: the observable spaces, by name.
        policy_space: the primitive space Π.
        change_threshold: the smallest normalised change that counts as a change.
    """

    def __init__(self, spaces: Mapping[str, Box], policy_space: Box, change_threshold: float = 1e-3) -> None:
        self.spaces = dict(spaces)
        self.policy_space = policy_space
        self.change_threshold = change_threshold
        self.before = {n: GrowingArray((b.dim,)) for n, b in self.spaces.items()}
        self.after = {n: GrowingArray((b.dim,)) for n, b in self.spaces.items()}
        self.changed = {n: GrowingArray((), dtype=bool) for n in self.spaces}
        self.failed = {n: GrowingArray((), dtype=bool) for n in self.spaces}
        self.primitive = GrowingArray((policy_space.dim,))
        self.episode = GrowingArray((), dtype=np.int64)

    def __len__(self) -> int:
        return len(self.primitive)

    def add(
        self,
        before: Mapping[str, np.ndarray],
        primitive: np.ndarray,
        after: Mapping[str, np.ndarray],
        episode: int,
    ) -> int:
        """Record one transition (raw values); return its index."""
        spaces = self.spaces.items()
        return self.add_normalised(
            {name: box.normalize(before[name]) for name, box in spaces},
            self.policy_space.normalize(primitive),
            {name: box.normalize(after[name]) for name, box in spaces},
            episode,
        )

    def add_normalised(
        self,
        before: Mapping[str, np.ndarray],
        primitive: np.ndarray,
        after: Mapping[str, np.ndarray],
        episode: int,
    ) -> int:
        """:meth:`add` for values already normalised (each space's ``normalize``), e.g. states
        the learner normalised for its planner anyway; return the transition's index."""
        threshold = self.change_threshold
        for name in self.spaces:
            b, a = before[name], after[name]
            self.before[name].append(b)
            self.after[name].append(a)
            self.changed[name].append(_moved(a, b, threshold))
            self.failed[name].append(False)
        self.episode.append(episode)
        return self.primitive.append(primitive)

    def mark_failed(self, row: int, space: str) -> None:
        """Mark transition ``row`` as a failed move of ``space`` (blocked by an obstacle): it
        becomes an obstacle of the planner and leaves the data of the models of ``space``."""
        self.failed[space].data[row] = True

    def usable(self, space: str, start: int = 0, end: int | None = None) -> np.ndarray:
        """Whether each transition from ``start`` to ``end`` changed ``space`` without failing."""
        end = len(self) if end is None else end
        return self.changed[space].data[start:end] & ~self.failed[space].data[start:end]

    def since(self, start: int) -> dict[str, np.ndarray]:
        """Which spaces changed in the transitions from ``start`` on: name → bool array."""
        return {n: c.data[start:] for n, c in self.changed.items()}

    _COLUMNS = ("before", "after", "changed", "failed")

    def state(self) -> dict:
        """Every recorded transition, failed-move marks included (for checkpoints)."""
        columns = {key: {n: a.state() for n, a in getattr(self, key).items()} for key in self._COLUMNS}
        return {**columns, "primitive": self.primitive.state(), "episode": self.episode.state()}

    def load_state(self, state: object) -> None:
        """Restore :meth:`state` into a log over the same spaces.

        Raises:
            KeyError, TypeError, ValueError: the state does not fit (missing spaces, columns of
                other shapes or lengths); the message names the column.
        """
        state = check_keys(state, (*self._COLUMNS, "primitive", "episode"), "transition log")
        load_rows(self.primitive, state["primitive"], "transition log.primitive")
        n = len(self.primitive)
        load_rows(self.episode, state["episode"], "transition log.episode", n)
        for key in self._COLUMNS:
            column = check_keys(state[key], self.spaces, f"transition log.{key}")
            for name, rows in column.items():
                load_rows(getattr(self, key)[name], rows, f"transition log.{key}.{name}", n)


def _moved(a: np.ndarray, b: np.ndarray, threshold: float) -> bool:
    """``bool(np.abs(a - b).max() > threshold)`` of two short vectors (a state of one space), in
    Python floats: numpy's calls cost more than the work. A NaN difference gives False, as
    numpy's max propagates it."""
    differences = [abs(v) for v in (a - b).tolist()]
    if any(v != v for v in differences):
        return False
    return max(differences) > threshold
