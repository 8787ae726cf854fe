"""The episode log of the SGIM-SAHT loop: what every episode chose and reached.

One row per episode: the goal subspace and strategy σ chosen, the policy's length, the procedure
(ω_i, ω_j) when one was built, the competence, the interest map's selection mode and whether the
environment failed; with the goal ω_g and the outcomes reached in every subspace Ω_i. The loop
(:class:`saht.learners.base.Learner`) appends to it; the run layer writes it as ``episodes.csv``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from saht.envs.base import Outcomes
from saht.core.interest import Selection
from saht.core.memory import GrowingArray

__all__ = ["EPISODE_COLUMNS", "EpisodeLog"]

#: What the loop records of every episode, as ``episodes.csv`` names its columns.
EPISODE_COLUMNS = (
    "episode",
    "goal_subspace",
    "strategy",
    "policy_length",
    "procedure",
    "competence",
    "mode",
    "failed",
)


class EpisodeLog:
    """Per-episode records: goal subspace, strategy, policy length, procedure, competence, mode,
    the goal ω_g and the outcomes the episode reached in each outcome subspace Ω_i.

    Args:
        subspaces: the outcome subspaces' names, in order.
        strategies: the strategies' names.
        dims: each subspace's dimension (goals and outcomes are stored only when given).
    """

    def __init__(
        self, subspaces: Sequence[str], strategies: Sequence[str], dims: Sequence[int] | None = None
    ) -> None:
        self.subspaces = list(subspaces)
        self.strategies = list(strategies)
        self.procedures: list[str] = []
        self._procedure_ids: dict[str, int] = {}
        self.goal_subspace = GrowingArray((), dtype=np.int16)
        self.strategy = GrowingArray((), dtype=np.int16)
        self.policy_length = GrowingArray((), dtype=np.int16)
        self.procedure = GrowingArray((), dtype=np.int16)
        self.competence = GrowingArray(())
        self.mode = GrowingArray((), dtype=np.int8)
        self.failed = GrowingArray((), dtype=bool)
        self.dims = dict(zip(self.subspaces, dims, strict=True)) if dims is not None else {}
        self.goal = GrowingArray((max(self.dims.values(), default=0),))
        self.outcome = {name: GrowingArray((dim,)) for name, dim in self.dims.items()}
        self._sub_ids = {name: i for i, name in enumerate(self.subspaces)}
        self._strat_ids = {name: i for i, name in enumerate(self.strategies)}
        self.primitives = 0
        self._columns = [getattr(self, name) for name in self._COLUMNS]
        self._rows = [self.goal, *self.outcome.values()] if self.dims else []
        self._committed = [*self._columns, *self._rows]
        self._buffers: list[np.ndarray] = []
        self._capacity = 0

    def __len__(self) -> int:
        return len(self.strategy)

    def primitives_before(self, episode: int) -> int:
        """Primitives executed by learning in the episodes before ``episode`` (the sum of their
        policy lengths: a failed episode counts its policy's primitives)."""
        return int(self.policy_length.data[:episode].sum(dtype=np.int64))

    def procedure_id(self, label: str | None) -> int:
        """Index of a procedure type label such as ``"object1+object2"`` (-1 for none)."""
        if label is None:
            return -1
        if label not in self._procedure_ids:
            self._procedure_ids[label] = len(self.procedures)
            self.procedures.append(label)
        return self._procedure_ids[label]

    #: The per-episode columns, as ``episodes.csv`` names them after its ``episode`` column.
    _COLUMNS = EPISODE_COLUMNS[1:]

    def state(self) -> dict:
        """Every column and the procedure labels (for checkpoints)."""
        return {
            "procedures": list(self.procedures),
            **{name: getattr(self, name).state() for name in self._COLUMNS},
            "goal": self.goal.state(),
            "outcomes": {name: rows.state() for name, rows in self.outcome.items()},
        }

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state` (a state saved before goals and outcomes were recorded gives
        NaN goals and outcomes for its episodes)."""
        self.procedures = []
        self._procedure_ids = {}
        self._capacity = 0  # the columns' buffers are replaced: cache them again
        for label in state["procedures"]:
            self.procedure_id(label)
        for name in self._COLUMNS:
            getattr(self, name).load_state(state[name])
        n = len(self)
        self.primitives = self.primitives_before(n)
        self.goal.load_state(state.get("goal", np.full((n, self.goal.data.shape[1]), np.nan)))
        outcomes = state.get("outcomes", {})
        for name, rows in self.outcome.items():
            rows.load_state(outcomes.get(name, np.full((n, self.dims[name]), np.nan)))

    def append(
        self,
        selection: Selection,
        length: int,
        procedure: str | None,
        comp: float,
        failed: bool,
        outcomes: Outcomes | None = None,
    ) -> None:
        """Record one episode (``outcomes``: what its whole policy reached; None if it failed).

        One write by index per column into preallocated buffers (not one append per column).
        """
        n = len(self.strategy)
        if n >= self._capacity:
            self._reserve(n + 1)
        sub, strat, length_, proc, comp_, mode, fail, *rows = self._buffers
        sub[n] = -1 if selection.subspace is None else self._sub_ids[selection.subspace]
        strat[n] = self._strat_ids[selection.strategy]
        length_[n] = length
        self.primitives += int(length)
        proc[n] = self.procedure_id(procedure)
        comp_[n] = comp
        mode[n] = selection.mode
        fail[n] = failed
        if rows:
            self._write_points(rows, n, selection.goal, outcomes or {})
        n += 1
        for column in self._committed:  # GrowingArray.commit(n + 1) of each, without the calls
            column._n = n

    def _write_points(
        self, rows: list[np.ndarray], n: int, goal: np.ndarray | None, outcomes: Outcomes
    ) -> None:
        """Row ``n`` of the goal ω_g (NaN-padded; all NaN without a goal) and of each subspace's
        outcome (NaN where none was reached)."""
        goal_rows, *outcome_rows = rows
        if goal is None:
            goal_rows[n] = np.nan
        elif len(goal) == goal_rows.shape[1]:
            goal_rows[n] = goal
        else:
            k = len(goal)
            goal_rows[n, :k] = goal
            goal_rows[n, k:] = np.nan
        for name, out in zip(self.outcome, outcome_rows, strict=True):
            out[n] = outcomes.get(name, np.nan)

    def _reserve(self, needed: int) -> None:
        """Grow every column to room for ``needed`` episodes (doubling) and cache its buffer."""
        needed = max(needed, 2 * self._capacity, 1024)
        self._buffers = [column.reserve(needed) for column in (*self._columns, *self._rows)]
        self._capacity = min(len(buffer) for buffer in self._buffers)
