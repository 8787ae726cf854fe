"""Learned sequences as macro-actions of the planner (the unified ``saht``, ``macro_actions``).

Every learning episode executed a complex policy; each of its prefixes π_1…π_k is a stored
sequence whose *context* (the model's context coding in the state it started from) and
*effect* (the change of Ω_i from its first primitive to its k-th) the transition log knows.
For a relative model M(Ω_i → O_j) these are macro-actions: from a tree node in a matching
context (within ``context_tolerance``), the macro moves Ω_i by its effect and leaves the
context it ended in. :class:`MacroLibrary` plans by growing a tree of such edges from the
current state, each edge a whole stored sequence, so the planner chains skills instead of
single model steps: A* on the number of edges (edges so far + the distance left ÷ the largest
macro effect), the ``branching`` children ending nearest the goal kept per node; a plan's
budget counts the macros' primitives.
A prefix is a macro only if its transitions are continuous (each starts where the previous
ended: the teachers' replayed demonstrations, logged back to back, are split at their resets).

The library of a model is built from the log's first n' transitions, n' the largest of 1, 2,
… growing by 10% that is ≤ the log's size (a function of the data only, so a resumed run
plans as an uninterrupted one).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from saht.learners.models.hierarchy import ModelRecord
from saht.learners.models.model import _epoch
from saht.learners.models.observation import TransitionLog
from saht.learners.planning.obstacles import ObstacleMap

__all__ = ["MacroLibrary", "MacroPlan"]


@dataclass
class MacroPlan:
    """A chain of macro-actions reaching a goal.

    Attributes:
        primitives: the raw primitives to execute, every macro's in order.
        waypoints: ``(n + 1, dim)`` normalised points of Ω_i: the start, then where each macro
            is expected to end.
        nodes: tree nodes expanded; queries: macros tested (context look-ups).
    """

    primitives: np.ndarray
    waypoints: np.ndarray
    nodes: int
    queries: int


class _Macros:
    """The macros of one model: start and end contexts, effects, first row and length."""

    def __init__(self, log: TransitionLog, record: ModelRecord, size: int, longest: int) -> None:
        model, spec = record.model, record.spec
        starts, lengths = _prefixes(log, size, longest)
        ends = starts + lengths - 1
        before, after = log.before, log.after
        self.effect = after[spec.outcome].data[ends] - before[spec.outcome].data[starts]
        self.start_context = _contexts(model, before, starts)
        self.end_context = _contexts(model, after, ends)
        self.starts, self.lengths, self.outcome = starts, lengths, spec.outcome
        keep = np.linalg.norm(self.effect, axis=1) > 1e-9  # a macro that moves nothing is no edge
        for name in ("effect", "start_context", "end_context", "starts", "lengths"):
            setattr(self, name, getattr(self, name)[keep])
        dim = self.start_context.shape[1]
        self.tree = _kd_tree(self.start_context) if dim and len(self.starts) else None

    def __len__(self) -> int:
        return len(self.starts)

    def matching(self, context: np.ndarray, tolerance: float) -> np.ndarray:
        """The macros whose start context lies within ``tolerance`` of ``context``."""
        if self.tree is None:
            return np.arange(len(self))
        return np.array(sorted(self.tree.query_ball_point(context, tolerance)), dtype=int)


def _prefixes(log: TransitionLog, size: int, longest: int) -> tuple[np.ndarray, np.ndarray]:
    """(first row, length) of every continuous prefix of at most ``longest`` transitions of
    each episode's block of rows among the first ``size``."""
    episode = log.episode.data[:size]
    continuous = np.ones(max(size - 1, 0), dtype=bool)
    for name in log.before:
        gap = np.abs(log.before[name].data[1:size] - log.after[name].data[: size - 1])
        continuous &= gap.reshape(len(gap), -1).max(axis=1) <= 1e-9
    continuous &= episode[1:] == episode[:-1]
    block_start = np.concatenate([[True], ~continuous]) if size else np.zeros(0, dtype=bool)
    firsts = np.flatnonzero(block_start)
    bounds = np.append(firsts, size)
    starts, lengths = [], []
    for first, end in zip(bounds[:-1], bounds[1:], strict=True):
        n = min(int(end - first), longest)
        starts += [first] * n
        lengths += range(1, n + 1)
    return np.array(starts, dtype=int), np.array(lengths, dtype=int)


def _contexts(model, states, rows: np.ndarray) -> np.ndarray:
    """The model's context coding of the states ``rows`` of ``states`` (log columns)."""
    spec = model.spec
    parts = [
        states[name].data[rows] - (states[spec.outcome].data[rows] if rel else 0.0)
        for name, rel in zip(spec.contexts, model.relative_context, strict=True)
    ]
    return np.hstack(parts) if parts else np.empty((len(rows), 0))


class MacroLibrary:
    """Macro-actions of every relative model of H, planned best first (module docstring).

    Args:
        log: the transition log.
        longest: the longest stored sequence used as one macro (``plan_budget``).
        context_tolerance: how far a node's context may be from a macro's start context.
        goal_tolerance: a plan ends within this distance of the goal.
        max_nodes: tree nodes expanded before giving up.
        branching: children kept per expanded node (the macros ending nearest the goal).
        scan: most macros checked against the learned obstacles per expanded node (nearest
            the goal first) for its ``branching`` free children; None: every matching one.
        primitive_only: macros only for models that take primitives (a higher model's coded
            context, e.g. the robot's place relative to an object, leaves out what else a
            stored push depended on).
    """

    def __init__(
        self,
        log: TransitionLog,
        longest: int,
        context_tolerance: float,
        goal_tolerance: float,
        max_nodes: int = 160,
        branching: int = 8,
        primitive_only: bool = False,
        scan: int | None = 512,
    ) -> None:
        self.log = log
        self.longest = int(longest)
        self.context_tolerance = context_tolerance
        self.goal_tolerance = goal_tolerance
        self.max_nodes = max_nodes
        self.branching = branching
        self.scan = scan if scan is not None else np.iinfo(np.int64).max
        self.primitive_only = primitive_only
        self._built: dict[str, tuple[int, _Macros]] = {}
        #: Nodes expanded and macros tested by the searches that found no chain (work no plan
        #: records), summed since the library was made: the learner counts each episode's share.
        self.unfound = np.zeros(2, dtype=np.int64)

    def macros(self, record: ModelRecord) -> _Macros:
        """The model's macros over the log's current epoch of transitions (cached per epoch)."""
        size = _epoch(len(self.log)) if len(self.log) else 0
        key = record.spec.label  # names the contexts too: a new coding is a new library
        built = self._built.get(key)
        if built is None or built[0] != size:
            built = (size, _Macros(self.log, record, size, self.longest))
            self._built[key] = built
        return built[1]

    def plan(
        self,
        record: ModelRecord,
        state: dict[str, np.ndarray],
        goal: np.ndarray,
        budget: int,
        obstacles: ObstacleMap | None = None,
    ) -> MacroPlan | None:
        """A chain of macros bringing the model's Ω_i from ``state`` to within
        ``goal_tolerance`` of the normalised ``goal`` in at most ``budget`` primitives, found
        with the fewest edges A* finds within ``max_nodes`` expansions; None when none is found
        (or the model is not relative: an absolute outcome has no effect to chain; or, with
        ``primitive_only``, the model does not take primitives). With ``obstacles`` (the learned
        obstacle map of Ω_i), a macro whose stored path, moved to the node, runs into an
        obstacle point is no edge there (a stored sequence knows nothing of the walls where
        it is replayed)."""
        if not record.spec.relative or budget < 1:
            return None
        if self.primitive_only and not record.model.feature_is_primitive:
            return None
        macros = self.macros(record)
        if not len(macros):
            return None
        start = state[record.spec.outcome]
        context = record.model.context_of(state)
        reach = max(float(np.linalg.norm(macros.effect, axis=1).max()), 1e-9)
        nodes = [(start, context, 0, -1, -1, 0)]  # position, context, primitives, parent, macro, edges
        frontier = [(float(np.linalg.norm(start - goal)) / reach, 0, 0)]
        expanded = queries = 0
        while frontier and expanded < self.max_nodes:
            _, _, index = heapq.heappop(frontier)
            position, node_context, used, _, _, edges = nodes[index]
            if index > 0 and np.linalg.norm(position - goal) <= self.goal_tolerance:
                return self._chain(macros, nodes, index, expanded, queries)
            expanded += 1
            found = macros.matching(node_context, self.context_tolerance)
            found = found[macros.lengths[found] <= budget - used] if len(found) else found
            queries += len(found)
            if not len(found):
                continue
            ends = np.clip(position + macros.effect[found], 0.0, 1.0)
            gaps = np.linalg.norm(ends - goal, axis=1)
            for j in self._free(macros, found, position, np.argsort(gaps, kind="stable"), obstacles):
                m = int(found[j])
                nodes.append(
                    (ends[j], macros.end_context[m], used + int(macros.lengths[m]), index, m, edges + 1)
                )
                estimate = edges + 1 + float(gaps[j]) / reach  # A*: edges so far + fewest left
                heapq.heappush(frontier, (estimate, nodes[-1][2], len(nodes) - 1))
        self.unfound += (expanded, queries)
        return None

    def _free(
        self, macros: _Macros, found: np.ndarray, position: np.ndarray, order: np.ndarray, obstacles
    ) -> list[int]:
        """The first ``branching`` of ``order`` (indices into ``found``) whose stored path of
        Ω_i, moved to start at ``position``, runs into no point of ``obstacles``; at most
        ``scan`` of ``order`` are checked (in chunks, each one vectorised check of every
        segment of its macros' paths)."""
        if obstacles is None or not len(obstacles):
            return [int(j) for j in order[: self.branching]]
        kept: list[int] = []
        chunk = 4 * self.branching
        for begin in range(0, min(len(order), self.scan), chunk):
            part = order[begin : min(begin + chunk, self.scan)]
            blocked = self._blocked_paths(macros, found[part], position, obstacles)
            for j in part[~blocked]:
                kept.append(int(j))
                if len(kept) == self.branching:
                    return kept
        return kept

    def _blocked_paths(
        self, macros: _Macros, chosen: np.ndarray, position: np.ndarray, obstacles: ObstacleMap
    ) -> np.ndarray:
        """For each macro of ``chosen``, whether its stored path of Ω_i (one segment per
        primitive), moved to start at ``position`` and clipped to the space, runs into an
        obstacle point."""
        firsts, lengths = macros.starts[chosen], macros.lengths[chosen]
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        owner = np.repeat(np.arange(len(chosen)), lengths)
        step = np.arange(int(lengths.sum())) - offsets[owner]
        rows = firsts[owner] + step
        before = self.log.before[macros.outcome].data
        after = self.log.after[macros.outcome].data
        origin = before[firsts][owner]
        starts = np.where((step == 0)[:, None], origin, after[rows - 1])
        ends = np.clip(after[rows] - origin + position, 0.0, 1.0)
        starts = np.clip(starts - origin + position, 0.0, 1.0)
        return np.logical_or.reduceat(obstacles.blocked_many(starts, ends), offsets)

    def _path(self, macros: _Macros, m: int, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The segments (starts, ends) of macro ``m``'s stored path of Ω_i (one per primitive),
        moved to start at ``position`` (clipped to the space, as the ends are): the one-macro
        reference of :meth:`_blocked_paths`."""
        first, n = int(macros.starts[m]), int(macros.lengths[m])
        column = self.log.after[macros.outcome].data
        origin = self.log.before[macros.outcome].data[first]
        points = np.vstack([origin, column[first : first + n]]) - origin + position
        points = np.clip(points, 0.0, 1.0)
        return points[:-1], points[1:]

    def _chain(self, macros: _Macros, nodes: list, index: int, expanded: int, queries: int) -> MacroPlan:
        """The plan of the tree path to node ``index``: its macros' primitives (raw, from the
        log) and the expected end of each."""
        chain = []
        while index > 0:
            chain.append(index)
            index = nodes[index][3]
        chain.reverse()
        space = self.log.policy_space
        primitives = []
        for i in chain:
            m = nodes[i][4]
            first = int(macros.starts[m])
            rows = self.log.primitive.data[first : first + int(macros.lengths[m])]
            primitives.append(space.denormalize(rows))
        waypoints = np.array([nodes[0][0]] + [nodes[i][0] for i in chain])
        return MacroPlan(np.vstack(primitives), waypoints, expanded, queries)


def _kd_tree(points: np.ndarray):
    """scipy's k-d tree over ``points``, imported on first use (scipy.spatial brings
    scipy.linalg, which a run that plans no macro-action need not load)."""
    from scipy.spatial import cKDTree

    return cKDTree(points)
