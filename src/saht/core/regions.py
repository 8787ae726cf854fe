"""The region trees of the interest maps R (docs/algorithms.md §3): a region of an outcome
subspace's partition with the episodes whose goals fell in it, where it is cut, and the tree's
checkpoint form. :mod:`saht.core.interest` holds the map built on them."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from saht.core._numeric import compiled
from saht.core.memory import GrowingArray

__all__ = ["Region", "best_cut", "leaf_of", "load_tree", "progress", "split_region", "tree_state"]


def progress(values: Sequence[float], window: int) -> float:
    """Progress over the last ``window`` values: |mean(newer half) − mean(older half)|."""
    n = min(len(values), window) // 2
    if n == 0:
        return 0.0
    recent = values[-2 * n :]
    return abs(sum(recent[n:]) - sum(recent[:n])) / n


class Region:
    """A region R of an outcome subspace's partition, in normalised coordinates.

    Holds the time-ordered goals, competences, strategies and policy lengths of the episodes
    whose goal fell in it (children inherit them when the region is split).
    """

    __slots__ = (
        "low",
        "high",
        "goals",
        "competences",
        "strategies",
        "lengths",
        "per_strategy",
        "split_dim",
        "split_value",
        "children",
        "leaf_id",
        "next_split",
        "lowest",
    )

    def __init__(self, low: np.ndarray, high: np.ndarray, n_strategies: int) -> None:
        self.low = low
        self.high = high
        self.goals = GrowingArray((low.size,), capacity=4)  # rows: 16 bytes a goal, not an array each
        self.competences: list[float] = []
        self.strategies: list[int] = []
        self.lengths: list[int] = []
        self.per_strategy: list[tuple[list[float], list[int]]] = [([], []) for _ in range(n_strategies)]
        self.split_dim = -1
        self.split_value = 0.0
        self.children: tuple[Region, Region] | None = None
        self.leaf_id = -1
        self.next_split = 0
        self.lowest = -1  # np.argmin(competences), kept as they come (mode 3 asks every time)

    def __len__(self) -> int:
        return len(self.competences)

    def add(self, goal: np.ndarray, competence: float, strategy: int, length: int) -> None:
        """Record one episode whose goal fell in this region."""
        lowest = self.lowest
        if lowest < 0:
            self.lowest = 0
        else:  # np.argmin's choice: the first NaN if any, else the first smallest
            current = self.competences[lowest]
            if current == current and (competence < current or competence != competence):
                self.lowest = len(self.competences)
        self.goals.append(goal)
        self.competences.append(competence)
        self.strategies.append(strategy)
        self.lengths.append(length)
        comps, lengths = self.per_strategy[strategy]
        comps.append(competence)
        lengths.append(length)

    def fill(
        self, goals: np.ndarray, competences: list[float], strategies: list[int], lengths: list[int]
    ) -> None:
        """:meth:`add` of every episode given (in their order) to an empty region, at once."""
        self.goals.extend(goals)
        self.competences, self.strategies, self.lengths = competences, strategies, lengths
        for competence, strategy, length in zip(competences, strategies, lengths, strict=True):
            comps, lens = self.per_strategy[strategy]
            comps.append(competence)
            lens.append(length)
        lowest = -1
        for i, competence in enumerate(competences):  # add's rule: the first NaN, else the first smallest
            if lowest < 0:
                lowest = 0
            else:
                current = competences[lowest]
                if current == current and (competence < current or competence != competence):
                    lowest = i
        self.lowest = lowest

    def child_for(self, goal: np.ndarray) -> Region:
        """The child region containing ``goal`` (the region must be split)."""
        assert self.children is not None
        return self.children[0] if goal[self.split_dim] < self.split_value else self.children[1]


def leaf_of(region: Region, goal: list[float]) -> Region:
    """The leaf under ``region`` containing ``goal`` (a list of floats: cheap comparisons)."""
    children = region.children
    while children is not None:
        region = children[0] if goal[region.split_dim] < region.split_value else children[1]
        children = region.children
    return region


def best_cut(region: Region, n_cuts: int, min_width: float, window: int) -> tuple[int, float] | None:
    """The cut maximising (progress_left − progress_right)²·|left|·|right| (ties: balance), among
    ``n_cuts`` quantiles per dimension, each side at least ``min_width`` wide (progress over the
    last ``window`` competences of each side)."""
    goals = region.goals.data
    comps = np.array(region.competences)
    quantiles = np.linspace(0.0, 1.0, n_cuts + 2)[1:-1]
    candidates = [
        (dim, value)
        for dim in range(goals.shape[1])
        for value in np.unique(np.quantile(goals[:, dim], quantiles))
        if not (value - region.low[dim] < min_width or region.high[dim] - value < min_width)
    ]
    sides = _sides_progress(goals, comps, candidates, window)
    best: tuple[float, float, int, float] | None = None
    for (dim, value), (n_left, pl, pr) in zip(candidates, sides, strict=True):
        if n_left == 0 or n_left == len(comps):
            continue
        balance = n_left * (len(comps) - n_left)
        key = ((pl - pr) ** 2 * balance, balance, dim, float(value))
        if best is None or key[:2] > best[:2]:
            best = key
    return None if best is None else (best[2], best[3])


def _sides_progress(
    goals: np.ndarray, comps: np.ndarray, candidates: list[tuple[int, float]], window: int
) -> list[tuple[int, float, float]]:
    """For every candidate cut (dim, value): the goals left of it and the :func:`progress` of the
    competences on each side, in one compiled pass where Python sums floats one after another
    from 0 as the kernel does (before 3.12, whose ``sum`` compensates); else as written."""
    if not candidates:
        return []
    if sys.version_info < (3, 12):
        dims = np.array([dim for dim, _ in candidates], dtype=np.int64)
        values = np.array([value for _, value in candidates], dtype=float)
        n_left = np.empty(len(candidates), dtype=np.int64)
        left, right = np.empty(len(candidates)), np.empty(len(candidates))
        scratch = np.empty(max(2, window))
        _cut_progress(np.ascontiguousarray(goals), comps, dims, values, window, n_left, left, right, scratch)
        return list(zip(n_left.tolist(), left.tolist(), right.tolist(), strict=True))
    return _sides_progress_reference(goals, comps, candidates, window)


def _sides_progress_reference(
    goals: np.ndarray, comps: np.ndarray, candidates: list[tuple[int, float]], window: int
) -> list[tuple[int, float, float]]:
    """:func:`_sides_progress` with numpy masks and :func:`progress` (the plain version)."""
    sides = []
    for dim, value in candidates:
        mask = goals[:, dim] < value
        sides.append(
            (int(mask.sum()), progress(comps[mask].tolist(), window), progress(comps[~mask].tolist(), window))
        )
    return sides


@compiled
def _cut_progress(goals, comps, dims, values, window, n_left, left, right, scratch):  # pragma: no cover
    """``n_left[c]``: the goals with ``goals[:, dims[c]] < values[c]``; ``left[c]``, ``right[c]``:
    :func:`progress` of the competences on each side, in time order (``scratch``: room for
    ``window`` values)."""
    for c in range(dims.shape[0]):
        column, value = goals[:, dims[c]], values[c]
        count = 0
        for i in range(column.shape[0]):
            if column[i] < value:
                count += 1
        n_left[c] = count
        left[c] = _side_progress(comps, column, value, True, count, window, scratch)
        right[c] = _side_progress(comps, column, value, False, column.shape[0] - count, window, scratch)


@compiled
def _side_progress(comps, column, value, is_left, count, window, scratch):  # pragma: no cover
    """:func:`progress` of the competences of one side of a cut (their last ``2·(min(count,
    window) // 2)``, summed one after another from 0 in time order, as Python's ``sum``)."""
    n = min(count, window) // 2
    if n == 0:
        return 0.0
    taken = 0
    i = column.shape[0] - 1
    while taken < 2 * n:  # the side's newest 2n competences, newest last in scratch[:2n]
        if (column[i] < value) == is_left:
            scratch[2 * n - 1 - taken] = comps[i]
            taken += 1
        i -= 1
    older = 0.0
    newer = 0.0
    for j in range(n):
        older += scratch[j]
        newer += scratch[n + j]
    return abs(newer - older) / n


def split_region(region: Region, dim: int, value: float, n_strategies: int) -> tuple[Region, Region]:
    """Cut ``region`` at ``value`` along ``dim``: its episodes go to the two children (in their
    order), the region keeps only the cut; return (left, right)."""
    left_high, right_low = region.high.copy(), region.low.copy()
    left_high[dim] = value
    right_low[dim] = value
    left = Region(region.low, left_high, n_strategies)
    right = Region(right_low, region.high, n_strategies)
    goals = region.goals.data
    goes_left = (goals[:, dim] < value).tolist()
    for child, side in ((left, True), (right, False)):
        chosen = [i for i, is_left in enumerate(goes_left) if is_left is side]
        child.fill(
            goals[chosen],
            [region.competences[i] for i in chosen],
            [region.strategies[i] for i in chosen],
            [region.lengths[i] for i in chosen],
        )
    region.split_dim, region.split_value, region.children = dim, value, (left, right)
    region.goals = GrowingArray((region.low.size,), capacity=1)
    region.competences, region.strategies, region.lengths = [], [], []
    region.lowest = -1
    region.per_strategy = []
    return left, right


def tree_state(root: Region) -> list[dict]:
    """The tree under ``root``, pre-order, each leaf with its data and slot (for checkpoints)."""
    nodes: list[dict] = []
    stack = [root]
    while stack:
        region = stack.pop()
        nodes.append(_region_state(region))
        if region.children is not None:
            stack.extend(reversed(region.children))
    return nodes


def _region_state(region: Region) -> dict:
    node = {
        "low": region.low,
        "high": region.high,
        "split_dim": region.split_dim,
        "split_value": region.split_value,
        "leaf_id": region.leaf_id,
        "next_split": region.next_split,
    }
    if region.children is None:
        node.update(
            goals=region.goals.state(),
            competences=np.array(region.competences, dtype=float),
            strategies=np.array(region.strategies, dtype=np.int64),
            lengths=np.array(region.lengths, dtype=np.int64),
        )
    return node


def load_tree(nodes: Sequence[dict], n_strategies: int, on_leaf: Callable[[Region], None]) -> Region:
    """The tree :func:`tree_state` wrote, rebuilt; ``on_leaf`` is called with every leaf."""
    return _load_region(iter(nodes), n_strategies, on_leaf)


def _load_region(nodes: Iterator[dict], n_strategies: int, on_leaf: Callable[[Region], None]) -> Region:
    node = next(nodes)
    region = Region(np.asarray(node["low"], dtype=float), np.asarray(node["high"], dtype=float), n_strategies)
    region.next_split = int(node["next_split"])
    if int(node["split_dim"]) >= 0:
        region.split_dim, region.split_value = int(node["split_dim"]), float(node["split_value"])
        region.per_strategy = []
        left = _load_region(nodes, n_strategies, on_leaf)
        right = _load_region(nodes, n_strategies, on_leaf)
        region.children = (left, right)
        return region
    for g, c, st, n in zip(
        np.asarray(node["goals"], dtype=float),
        node["competences"],
        node["strategies"],
        node["lengths"],
        strict=True,
    ):
        region.add(g, float(c), int(st), int(n))
    region.leaf_id = int(node["leaf_id"])
    on_leaf(region)
    return region
