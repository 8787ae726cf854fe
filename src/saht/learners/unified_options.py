"""The unified ``saht``'s own switches (docs/saht.md) and its record of planning work.

:class:`SahtParams` is CHIME's numbers plus the choices of the unified learner that each
ablation switches: recall as the planner's first proposal, its closed-loop repair, one learning
progress for every module, social guidance for the hierarchy H. :class:`PlanningWork` counts
what planning cost in every learning episode (``planning.csv``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from saht.core.memory import GrowingArray
from saht.core.ranges import Range
from saht.learners.chime import ChimeParams
from saht.learners.models.restore import check_keys, load_rows

__all__ = ["PLANNING_COLUMNS", "PlanningWork", "SahtParams", "saht_params"]


@dataclass(frozen=True)
class SahtParams(ChimeParams):
    """CHIME's numbers plus the unified learner's switches (*ours*: the paper names the
    ingredients, not these rules).

    Attributes:
        recall: how a planned episode (and, with ``eval_choice=predicted``, a test goal) uses the
            best recalled policy: ``predicted`` (recall when H's forward models predict it ends
            at least as close to the goal as the planner's own estimate of its plan, from the
            current context; else plan), ``always`` (recall first, then plan) or ``off`` (plan
            only, as before).
        repair: execute a recalled policy closed loop: each primitive predicted by H's forward
            models, and when the observed state leaves ``repair_tolerance`` of the prediction,
            replan from there (false: the recalled policy runs open loop to its end).
        repair_tolerance: normalised distance between observed and predicted state beyond which
            a recalled policy is repaired.
        module_choice: ``progress`` (one learning progress per (outcome subspace or model,
            strategy) on the γ-free competence scale; modules drawn ∝ |LP| ÷ cost with
            ε-random choice) or ``interest`` (each map ∝ its mean interest + ``model_floor``).
        progress_epsilon: ε, the probability of a uniformly random (module, strategy).
        teacher_transitions: the teachers' policy demonstrations enter H's transition log, and
            their procedural demonstrations' subgoal pairs are tested as models by H's
            correlation test.
        goal_predictor: with ``module_choice=progress``, goals of a one-dimensional subspace
            (the reward) are drawn by a learned competence predictor per goal (∝ the change
            of its prediction between the older and newer half of the module's window) in
            place of the interest map's regions.
        macro_actions: the stored sequences (every executed policy's prefixes, whose context
            and effect the transition log knows) are macro-actions: before a tree of model
            steps, the planner seeks a chain of them to the goal, within the budget; for the
            models that take primitives (``primitive``: the learner's own body, whose context
            coding says all a sequence's effect depends on), for every relative model
            (``all``), or never (``off``).
    """

    recall: str = "predicted"
    repair: bool = True
    repair_tolerance: float = 0.05
    module_choice: str = "progress"
    progress_epsilon: float = 0.2
    teacher_transitions: bool = True
    goal_predictor: bool = True
    macro_actions: str = "primitive"

    #: The range of every numeric parameter (CHIME's, then the unified learner's own).
    RANGES: ClassVar[dict[str, Range]] = {
        **ChimeParams.RANGES,
        "repair_tolerance": Range(0, 1),
        "progress_epsilon": Range(0, 1),
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.recall not in ("predicted", "always", "off"):
            raise ValueError(f"recall={self.recall!r}: expected predicted, always or off")
        if self.module_choice not in ("progress", "interest"):
            raise ValueError(f"module_choice={self.module_choice!r}: expected progress or interest")
        if self.macro_actions not in ("primitive", "all", "off"):
            raise ValueError(f"macro_actions={self.macro_actions!r}: expected primitive, all or off")


def saht_params(options: ChimeParams | None) -> SahtParams:
    """``options`` as :class:`SahtParams` (a plain :class:`ChimeParams` keeps its numbers and
    takes the unified learner's default switches)."""
    if isinstance(options, SahtParams):
        return options
    if options is None:
        return SahtParams()
    return SahtParams(**{f.name: getattr(options, f.name) for f in dataclasses.fields(ChimeParams)})


#: The columns of ``planning.csv``: one row per learning episode that planned.
PLANNING_COLUMNS = ("episode", "plans", "nodes", "model_queries", "recalled", "repaired", "macro_edges")


class PlanningWork:
    """What planning cost in each learning episode: plans built, tree nodes expanded (those of
    macro-action searches that found no chain included), model queries (the planner's move
    tests, the executor's inverse look-ups, the macros tested), primitives run
    from a recalled policy, whether a recalled policy was repaired, and the macro-action
    edges of its plans; the process time
    spent planning is kept apart (a measurement, not in checkpoints)."""

    _FIELDS = ("episode", "plans", "nodes", "queries", "recalled", "repaired", "macros")

    def __init__(self) -> None:
        for name in self._FIELDS:
            setattr(self, name, GrowingArray((), dtype=np.int64))
        self.seconds: list[float] = []

    def __len__(self) -> int:
        return len(self.episode)

    def add(self, episode: int, executor, recalled: int, repaired: bool, unfound=(0, 0)) -> None:
        """Record one episode's executor (its plans and queries) and the ``unfound`` (nodes,
        queries) of its macro-action searches that found no chain."""
        plans = executor.plans
        self.episode.append(episode)
        self.plans.append(len(plans))
        self.nodes.append(sum(p.nodes for p in plans) + int(unfound[0]))
        self.queries.append(sum(p.queries for p in plans) + executor.inverse_queries + int(unfound[1]))
        self.recalled.append(recalled)
        self.repaired.append(int(repaired))
        self.macros.append(sum(p.macros for p in plans))
        self.seconds.append(executor.planning_seconds)

    def rows(self) -> list[list[int]]:
        """The rows of ``planning.csv``."""
        return np.column_stack([getattr(self, n).data for n in self._FIELDS]).tolist() if len(self) else []

    def seconds_by_fifth(self, episodes: int) -> list[float]:
        """Mean process seconds of planning per planned goal in each fifth of the ``episodes``
        (NaN where none planned; this process's episodes only, after a resume)."""
        fifths = [[] for _ in range(5)]
        for episode, seconds in zip(self.episode.data[-len(self.seconds) :], self.seconds, strict=True):
            fifths[min(4, 5 * int(episode) // max(episodes, 1))].append(seconds)
        return [float(np.mean(f)) if f else float("nan") for f in fifths]

    def state(self) -> dict:
        """The counts of every planned episode."""
        return {name: getattr(self, name).state() for name in self._FIELDS}

    def load_state(self, state: object) -> None:
        """Restore :meth:`state`."""
        state = check_keys(state, self._FIELDS, "planning work")
        n = None
        for name in self._FIELDS:
            array = GrowingArray((), dtype=np.int64)
            load_rows(array, state[name], f"planning work.{name}", n)
            setattr(self, name, array)
            n = len(array)
        self.seconds = []
