"""Episodic memory of SGIM-SAHT: every executed policy prefix and the outcomes it reached.

One data point is stored per executed prefix π_1..π_k of a complex policy (docs/algorithms.md §2), with its
length k. Each outcome subspace Ω_i has its own nearest-neighbour index over the (normalised)
outcomes reached in it, so inverse look-ups ("which known policy reached nearest ω_g?") stay cheap
as memory grows to 10^6 points: a compiled grid over older points, brought up to date every few
thousand inserts, plus a scanned buffer of recent ones (:mod:`saht.core.memory_grid`; the speed:
``benchmarks/bench_core.py``). Which neighbours are returned is defined by (distance, insertion
index) with one summation order (docs/design.md, "Memory"; :mod:`saht.core.memory_reference`).
Storage is preallocated arrays that double when full (the policies: blocks of rows, never
copied); nothing copies the whole memory per episode.

The memory is split by concern: its storage (:mod:`saht.core.memory_storage`: the policies and
their prefixes' data points), its inverse look-up (:mod:`saht.core.memory_index`: one index of
outcomes per subspace) and its checkpoint form (:mod:`saht.core.memory_checkpoint`); this module
holds :class:`EpisodicMemory`, which puts them together and answers the learner's look-ups.

**Contextual memory** (the learner parameter ``context``; the API other modules use):

- ``EpisodicMemory(policy_space, outcome_spaces, n_max, context_space=box, context_weight=w)``
  makes a contextual memory (:attr:`EpisodicMemory.contextual`); without ``context_space`` it is
  the plain memory, bit for bit as before.
- ``add(policy, prefix_outcomes, context=c0, prefix_contexts=[c1, ..., cn])``: ``c0`` is the
  context the episode started from (every prefix keeps it), ``c_k`` the context prefix k left.
- Every look-up (``nearest``, ``best_point``, ``best_policy``; ``best_policies`` with
  ``contexts``) takes ``context=c``, the context the policy would start from; a contextual
  memory requires it, a plain one refuses it.
- ``point_end_context(point)``: the context a stored prefix left (where a procedure's second
  part is predicted to start, :func:`saht.core.procedures.procedure_policy`).

The rule: the k candidates are the stored outcomes nearest in the joint (outcome, start context)
space, at distance ``√(‖ω_n − ω_g,n‖²/d_ω + w²·‖c_n − c_n,now‖²/d_c)`` (ω_n, c_n normalised to
[0, 1] in their boxes; :class:`~saht.core.memory_index.ContextualOutcomeIndex`), the nearest
neighbour in (context, goal) of Forestier et al.'s contextual goal exploration; among them the
cost-weighted choice ‖·‖·γ^n as without context. ``w`` (``context_weight``, default 1) weighs a
context mismatch across its whole box like an outcome error across its whole box.
:func:`saht.core.memory_reference.contextual_best_point` computes the same by brute force.

With ``context_frames`` (the learner parameter ``context=relative``), the subspaces a world marks
relative are looked up in the frame of their start context: a stored ω reached from c counts as
``f(ω, c)`` and a goal ω_g from the current c_now as ``f(ω_g, c_now)`` (the playground: positions
in the robot's start frame, so that a move learnt from one start serves every start), normalised
in the frame's box; the context term is unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from saht.core.memory_checkpoint import load_memory_state, memory_state
from saht.core.memory_index import ContextualOutcomeIndex, NearestNeighbourIndex, OutcomeIndex, PolicyIndex
from saht.core.memory_storage import ChunkedRows, ContextStore, GrowingArray, PolicyStore
from saht.core.spaces import Box

#: A subspace's map to the frame of a start context: ``f(outcomes, contexts) -> relative outcomes``.
Frame = Callable[[np.ndarray, np.ndarray], np.ndarray]

# The memory's parts are importable from here too (their homes: memory_storage, memory_index).
__all__ = ["EpisodicMemory", "ChunkedRows", "GrowingArray", "NearestNeighbourIndex", "PolicyIndex"]


class EpisodicMemory:
    """The learner's episodic memory: policies, procedures and the outcomes of every prefix.

    Args:
        policy_space: the primitive space Π.
        outcome_spaces: the outcome subspaces Ω_i, by name.
        max_policy_length: n_max, the longest complex policy that will be stored.
        context_space: the world's context (None: a plain memory, no context kept).
        context_weight: w, the weight of the context in the joint distance (see the module).
        context_frames: for subspaces looked up relative to their start context (the learner
            parameter ``context=relative``), ``(box, f)``: the box of the relative outcomes and
            ``f(outcomes, contexts)`` mapping raw outcomes to the context's frame (the world's
            :meth:`~saht.envs.base.Environment.relative_outcome`); other subspaces as they are.
    """

    def __init__(
        self,
        policy_space: Box,
        outcome_spaces: dict[str, Box],
        max_policy_length: int,
        context_space: Box | None = None,
        context_weight: float = 1.0,
        context_frames: Mapping[str, tuple[Box, Frame]] | None = None,
    ):
        self.policy_space = policy_space
        self.outcome_spaces = dict(outcome_spaces)
        self.max_policy_length = max_policy_length
        self.store = PolicyStore(policy_space.dim, max_policy_length)
        self._subspaces = {name: OutcomeIndex(box) for name, box in outcome_spaces.items()}
        self._primitive_index: PolicyIndex | None = None
        self.procedures: dict[str, list[tuple[int, object]]] = {}
        self.context_space, self.context_weight = context_space, float(context_weight)
        self.contexts = None if context_space is None else ContextStore(context_space.dim)
        frames = dict(context_frames or {})
        if frames and context_space is None:
            raise ValueError("relative outcomes (context_frames) need a contextual memory (context_space)")
        unknown = sorted(set(frames) - set(outcome_spaces))
        if unknown:
            raise ValueError(f"context_frames name unknown outcome subspaces: {', '.join(unknown)}")
        self.relative_subspaces = tuple(name for name in outcome_spaces if name in frames)
        self._joint = {
            name: ContextualOutcomeIndex(box, context_space, self.context_weight, frames.get(name))
            for name, box in (outcome_spaces.items() if context_space is not None else ())
        }

    @property
    def contextual(self) -> bool:
        """Whether this memory keeps contexts (and every look-up needs one)."""
        return self.contexts is not None

    @property
    def n_episodes(self) -> int:
        """Number of stored policies (one per episode)."""
        return len(self.store.policies)

    @property
    def n_points(self) -> int:
        """Number of stored data points (one per executed prefix)."""
        return len(self.store.point_policy)

    def n_outcomes(self, subspace: str) -> int:
        """Number of outcomes stored in ``subspace``."""
        return len(self._subspaces[subspace].index)

    def add(
        self,
        policy: np.ndarray,
        prefix_outcomes: Sequence[dict[str, np.ndarray]],
        context: np.ndarray | None = None,
        prefix_contexts: Sequence[np.ndarray] | None = None,
    ) -> int:
        """Store an executed policy and the outcomes after each of its prefixes; return its row.

        ``prefix_outcomes[k]`` are the outcomes of the prefix of length k + 1; a contextual
        memory also needs ``context`` (where the episode started) and ``prefix_contexts[k]``
        (the context the prefix of length k + 1 left).
        """
        if self.contexts is not None:
            return self._add_contextual(policy, prefix_outcomes, context, prefix_contexts)
        self._no_context(context)
        store = self.store
        row = store.add_policy(policy)
        subspaces = self._subspaces
        for k, outcomes in enumerate(prefix_outcomes):
            point_id = store.add_point(row, k + 1)
            for name, outcome in outcomes.items():
                subspaces[name].add(outcome, point_id)
        if self._primitive_index is not None:
            for primitive in policy:
                self._primitive_index.add(primitive)
        return row

    def _add_contextual(self, policy, prefix_outcomes, context, prefix_contexts) -> int:
        if context is None or prefix_contexts is None or len(prefix_contexts) != len(prefix_outcomes):
            raise ValueError("a contextual memory stores each policy with its start and prefix contexts")
        store, contexts = self.store, self.contexts
        row = store.add_policy(policy)
        contexts.start.append(context)
        start = contexts.start.data[row]
        for k, outcomes in enumerate(prefix_outcomes):
            point_id = store.add_point(row, k + 1)
            contexts.end.append(prefix_contexts[k])
            for name, outcome in outcomes.items():
                self._subspaces[name].add(outcome, point_id)
                self._joint[name].add(outcome, start)
        if self._primitive_index is not None:
            for primitive in policy:
                self._primitive_index.add(primitive)
        return row

    def _no_context(self, context) -> None:
        if context is not None:
            raise ValueError("a plain memory (no context_space) takes no context")

    def point_end_context(self, point_id: int) -> np.ndarray:
        """The context data point ``point_id``'s prefix left (a contextual memory's)."""
        return self.contexts.end.data[point_id].copy()

    def point_start_context(self, point_id: int) -> np.ndarray:
        """The context data point ``point_id``'s episode started from (a contextual memory's)."""
        return self.contexts.start.data[self.store.point_policy.data[point_id]].copy()

    def policy(self, row: int) -> np.ndarray:
        """The complex policy stored at ``row``, shape ``(n, N)``."""
        return self.store.policy(row)

    def point_policy(self, point_id: int) -> np.ndarray:
        """The prefix policy of data point ``point_id``, shape ``(k, N)``."""
        return self.store.point_policy_of(point_id)

    def point_lengths(self, point_ids: np.ndarray) -> np.ndarray:
        """Policy lengths of data points."""
        return self.store.point_length.data[point_ids]

    def outcomes(self, subspace: str) -> np.ndarray:
        """All outcomes stored in ``subspace``, normalised, in insertion order (a view)."""
        return self._subspaces[subspace].index.points

    def outcome_point_ids(self, subspace: str) -> np.ndarray:
        """The data point of each stored outcome of ``subspace`` (a view)."""
        return self._subspaces[subspace].point_ids.data

    def outcome_policy_rows(self, subspace: str) -> np.ndarray:
        """The stored policy (its row, one per stored episode) of each stored outcome of
        ``subspace``, non-decreasing in insertion order."""
        return self.store.point_policy.data[self.outcome_point_ids(subspace)]

    def nearest(
        self, subspace: str, goal: np.ndarray, k: int, context: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """k nearest stored outcomes to ``goal`` (raw units) in ``subspace`` (a contextual
        memory: nearest in the joint space to (``goal``, ``context``), see the module).

        Returns:
            (normalised distances divided by √dim, or the joint distances; outcome indices in
            ``subspace``).
        """
        if self.contexts is not None:
            joint = self._joint[subspace]
            return joint.index.query(joint.joint(goal, self._context(context)), k)
        self._no_context(context)
        sub = self._subspaces[subspace]
        dist, idx = sub.index.query(sub.normalize(goal), k)
        return dist / sub.sqrt_dim, idx

    def nearest_with_mean(
        self, subspace: str, goal: np.ndarray, k: int, n_mean: int
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """A plain memory's :meth:`nearest` and the mean of its first ``n_mean`` distances (NaN
        when none is stored), in one compiled call where it can: the same numbers as
        :meth:`nearest` then ``np.add.reduce(dist[:n_mean]) / len(dist[:n_mean])``."""
        if self.contexts is not None:
            raise ValueError("nearest_with_mean is a plain memory's look-up; a contextual one uses nearest")
        return self._subspaces[subspace].nearest_with_mean(goal, k, n_mean)

    def _context(self, context) -> np.ndarray:
        if context is None:
            raise ValueError("a contextual memory's look-ups need the context they start from")
        return context

    def nearest_point(self, subspace: str, outcome: int) -> int:
        """The data point of stored outcome ``outcome`` of ``subspace`` (:meth:`choose_point`'s
        choice when γ = 1 and the outcome is the nearest)."""
        return int(self._subspaces[subspace].point_ids._data[outcome])

    def choose_point(
        self,
        subspace: str,
        dist: np.ndarray,
        idx: np.ndarray,
        gamma: float = 1.0,
        max_length: int | None = None,
    ) -> tuple[int, float]:
        """Among outcomes ``idx`` of ``subspace`` at distances ``dist`` (nearest first), the data
        point minimising the cost-weighted distance ‖ω − ω_g‖·γ^n, with that distance.

        With ``max_length``, points of longer policies are passed over unless none is shorter.
        """
        point_ids = self._subspaces[subspace].point_ids._data[idx]
        if gamma == 1.0 and max_length is None:
            return int(point_ids[0]), float(dist[0])
        lengths = self.store.point_length._data[point_ids]
        weighted = dist * gamma**lengths if gamma != 1.0 else dist.copy()
        if max_length is not None and np.any(lengths <= max_length):
            weighted[lengths > max_length] = np.inf
        best = int(np.argmin(weighted))
        return int(point_ids[best]), float(weighted[best])

    def best_point(
        self,
        subspace: str,
        goal: np.ndarray,
        gamma: float = 1.0,
        k: int = 10,
        max_length: int | None = None,
        context: np.ndarray | None = None,
    ) -> tuple[int, float] | None:
        """Inverse look-up: the data point minimising ‖ω − ω_g‖·γ^n among the k nearest outcomes
        (preferring policies of at most ``max_length`` primitives when given).

        Returns:
            (data point id, its cost-weighted normalised distance), or None if ``subspace``
            holds no outcome yet.
        """
        narrow = gamma == 1.0 and max_length is None
        dist, idx = self.nearest(subspace, goal, 1 if narrow else k, context)
        if len(idx) == 0:
            return None
        return self.choose_point(subspace, dist, idx, gamma, max_length)

    def best_policy(
        self,
        subspace: str,
        goal: np.ndarray,
        gamma: float = 1.0,
        k: int = 10,
        max_length: int | None = None,
        context: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """The stored (prefix) policy whose outcome best reaches ``goal`` (see :meth:`best_point`),
        cut to ``max_length`` primitives when given."""
        found = self.best_point(subspace, goal, gamma, k, max_length, context)
        return None if found is None else self.point_policy(found[0])[:max_length]

    def best_policies(
        self,
        subspace: str,
        goals: np.ndarray,
        gamma: float = 1.0,
        k: int = 10,
        max_length: int | None = None,
        contexts: np.ndarray | None = None,
    ) -> list[np.ndarray | None]:
        """:meth:`best_policy` of every row of ``goals`` (raw units), their k-NN look-ups made in
        one batched search (the same neighbours, in the same order, as one by one); a
        contextual memory needs ``contexts``, one row per goal."""
        sub = self._subspaces[subspace]
        goals = np.asarray(goals, dtype=float).reshape(-1, sub.space.dim)
        if len(sub.index) == 0:
            return [None] * len(goals)
        narrow = gamma == 1.0 and max_length is None
        if self.contexts is not None:
            joint = self._joint[subspace]
            contexts = np.asarray(self._context(contexts), dtype=float).reshape(len(goals), -1)
            dist, idx = joint.index.query_batch(joint.joint(goals, contexts), 1 if narrow else k)
        else:
            self._no_context(contexts)
            dist, idx = sub.index.query_batch(sub.normalize(goals), 1 if narrow else k)
            dist = dist / sub.sqrt_dim
        chosen = (
            self.choose_point(subspace, d, i, gamma, max_length)[0] for d, i in zip(dist, idx, strict=True)
        )
        return [self.point_policy(point)[:max_length] for point in chosen]

    def state(self) -> dict:
        """Everything stored, as arrays (for checkpoints; :mod:`saht.core.memory_checkpoint`)."""
        return memory_state(self)

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`."""
        load_memory_state(self, state)

    def nearest_primitives(self, primitive: np.ndarray, k: int = 1) -> np.ndarray:
        """The k stored primitives nearest ``primitive`` (the index over policies, built lazily)."""
        if self._primitive_index is None:
            self._primitive_index = PolicyIndex(self.policy_space.dim)
            for row in range(self.n_episodes):
                for primitive_row in self.policy(row):
                    self._primitive_index.add(primitive_row)
        _, idx = self._primitive_index.query(primitive, k)
        return self._primitive_index.primitives[idx].copy()
