"""Interest maps R of SAGG-RIAC / SGIM-ACTS (docs/algorithms.md §3).

Each outcome subspace Ω_i is partitioned by a region tree. Every region keeps, per strategy σ,
the time-ordered competences of episodes whose goal fell in it; its interest for σ is the
progress (absolute change of mean competence between the older and newer half of the last ζ
values) divided by the strategy's cost, and, for the SGIM-PB family, by the mean policy length
used. A region holding more than g_max goals is cut where the progress differs most between the
two sides. Each episode a (subspace, region, strategy) and a goal are chosen in one of three modes.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from saht.core._numeric import compiled
from saht.core.errors import ConfigError
from saht.core.regions import Region, best_cut, leaf_of, load_tree, progress, split_region, tree_state
from saht.core.spaces import Box

__all__ = ["InterestConfig", "Region", "InterestMap", "Selection", "draw_order", "interest_maps", "progress"]


@dataclass(frozen=True)
class InterestConfig:
    """Every number of the interest map, with docs/algorithms.md §3's defaults.

    Attributes:
        window: ζ, the number of latest competences per (region, strategy) that progress uses.
        max_points: g_max, a region holding more goals than this is split.
        n_cuts: candidate cuts tried per dimension (at quantiles of the region's goals).
        min_width: no region narrower than this fraction of the space in any dimension.
        top_regions: mode 1 and 3 choose among this many most interesting (region, strategy).
        mode_probabilities: probabilities of modes 1, 2 and 3.
        mode3_noise: noise (fraction of the space) added to the lowest-competence goal in mode 3.
        divide_by_length: divide interest by the mean policy length (SGIM-PB).
    """

    window: int = 20
    max_points: int = 50
    n_cuts: int = 20
    min_width: float = 0.05
    top_regions: int = 10
    mode_probabilities: tuple[float, float, float] = (0.6, 0.2, 0.2)
    mode3_noise: float = 0.05
    divide_by_length: bool = False

    def __post_init__(self) -> None:
        if self.window < 2 or self.max_points < 2 or self.n_cuts < 1 or self.top_regions < 1:
            raise ConfigError("interest map: window and max_points must be >= 2, n_cuts and top_regions >= 1")
        if not 0.0 <= self.min_width < 0.5:
            raise ConfigError(f"interest map: min_width must be in [0, 0.5), got {self.min_width}")
        probs = tuple(float(p) for p in self.mode_probabilities)
        if len(probs) != 3 or min(probs) < 0 or not math.isclose(sum(probs), 1.0):
            raise ConfigError(
                f"interest map: mode_probabilities must be 3 non-negative numbers summing to 1, "
                f"got {self.mode_probabilities}"
            )


def _clip_unit(goal: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """``np.clip(goal, 0, 1)`` (``goal`` itself when inside already: its values are the same)
    and its values as a list of floats."""
    if type(goal) is np.ndarray and goal.dtype == np.float64:
        values = goal.tolist()
        if min(values) >= 0.0 and max(values) <= 1.0:
            return goal, values
    clipped = np.clip(goal, 0.0, 1.0)
    return clipped, clipped.tolist()


def draw_order(interest: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``min(k, interest.size)`` candidates of a draw in modes 1 and 3 (flat (region,
    strategy) indices, by interest descending, then region slot and strategy; NaN last) and the
    cumulative sums of their interests, one after another: the rule of docs/design.md, compiled
    (:func:`saht.core.interest_reference.draw_order` is the plain version)."""
    flat = np.ascontiguousarray(interest, dtype=float).ravel()
    k = min(k, flat.size)
    top, cumulative = np.zeros(k, dtype=np.int64), np.zeros(k)
    count = _draw_order(flat, k, top, cumulative)
    return top[:count].astype(np.intp), cumulative[:count]


@compiled
def _draw_order(flat, k, top, cumulative):  # pragma: no cover - compiled
    """Fill ``top`` with the first ``k`` flat indices of the draw order and ``cumulative`` with
    their running sums; return how many (``min(k, flat.size)``). One pass: each value goes in
    only before a later one of the list (a larger value, or a number before a NaN), so equal
    values keep their index order."""
    count = 0
    for i in range(flat.size):
        v = flat[i]
        if count == k:
            last = flat[top[k - 1]]
            if not (v > last or (v == v and last != last)):
                continue
            pos = k - 1
        else:
            pos = count
            count += 1
        while pos > 0:
            before = flat[top[pos - 1]]
            if v > before or (v == v and before != before):
                top[pos] = top[pos - 1]
                pos -= 1
            else:
                break
        top[pos] = i
    total = 0.0
    for j in range(count):
        total += flat[top[j]]
        cumulative[j] = total
    return count


@dataclass(frozen=True)
class Selection:
    """What the interest map chose for one episode: subspace, strategy, goal and selection mode."""

    subspace: str
    strategy: str
    goal: np.ndarray
    goal_normalized: np.ndarray
    mode: int


class InterestMap:
    """The interest map R over several outcome subspaces and strategies.

    Args:
        spaces: the outcome subspaces Ω_i, by name.
        strategies: strategy names.
        costs: cost of each strategy (interest is divided by it); default 1.
        available: for each subspace, the strategies that may be used on it (default: all).
        config: the numbers of docs/algorithms.md §3.
    """

    def __init__(
        self,
        spaces: Mapping[str, Box],
        strategies: Sequence[str],
        costs: Mapping[str, float] | None = None,
        available: Mapping[str, Sequence[str]] | None = None,
        config: InterestConfig | None = None,
    ) -> None:
        self.spaces = dict(spaces)
        self.strategy_names = list(strategies)
        self.config = config or InterestConfig()
        self._subspace_names = list(self.spaces)
        self._strategy_index = {s: i for i, s in enumerate(self.strategy_names)}
        costs = dict(costs or {})
        self._costs = np.array([float(costs.get(s, 1.0)) for s in self.strategy_names])
        avail = available or dict.fromkeys(self.spaces, self.strategy_names)
        self._available = np.zeros((len(self.spaces), len(self.strategy_names)), dtype=bool)
        for i, name in enumerate(self._subspace_names):
            for s in avail.get(name, ()):
                self._available[i, self._strategy_index[s]] = True
        self._available_lists = self._available.tolist()
        self._cost_list = self._costs.tolist()
        self._mode2_pairs = np.argwhere(self._available)
        if len(self._mode2_pairs) == 0:
            raise ConfigError("interest map: no strategy is available on any subspace")
        self.roots: dict[str, Region] = {}
        self._leaves: list[tuple[int, Region]] = []
        self._interest = np.zeros((16, len(self.strategy_names)))
        self._top = np.zeros(self.config.top_regions, dtype=np.int64)
        self._cumulative = np.zeros(self.config.top_regions)
        for i, name in enumerate(self._subspace_names):
            dim = self.spaces[name].dim
            root = Region(np.zeros(dim), np.ones(dim), len(self.strategy_names))
            self.roots[name] = root
            self._add_leaf(i, root)

    # -- bookkeeping -------------------------------------------------------------------------
    def _add_leaf(self, subspace_index: int, region: Region) -> None:
        region.leaf_id = len(self._leaves)
        self._leaves.append((subspace_index, region))
        if region.leaf_id >= len(self._interest):
            bigger = np.zeros((2 * len(self._interest), self._interest.shape[1]))
            bigger[: len(self._interest)] = self._interest
            self._interest = bigger
        self._refresh(region)

    def _refresh(self, region: Region) -> None:
        """Recompute the interest of every strategy in ``region``."""
        for s in range(len(region.per_strategy)):
            self._refresh_one(region, s)

    def _refresh_one(self, region: Region, s: int) -> None:
        """Recompute the interest of (``region``, strategy ``s``) from its competences."""
        comps, lengths = region.per_strategy[s]
        if len(comps) < 2 or not self._available_lists[self._leaves[region.leaf_id][0]][s]:
            value = 0.0
        else:
            window = self.config.window
            value = progress(comps, window) / self._cost_list[s]
            if self.config.divide_by_length:
                recent = lengths[-window:]
                value /= sum(recent) / len(recent)
        self._interest[region.leaf_id, s] = value

    def leaf(self, subspace: str, goal_normalized: np.ndarray) -> Region:
        """The leaf region of ``subspace`` that contains a normalised goal."""
        return leaf_of(self.roots[subspace], np.asarray(goal_normalized, dtype=float).tolist())

    def leaves(self, subspace: str | None = None) -> list[Region]:
        """Current leaf regions (of one subspace, or all)."""
        if subspace is None:
            return [r for _, r in self._leaves]
        i = self._subspace_names.index(subspace)
        return [r for s, r in self._leaves if s == i]

    def interest(self, region: Region, strategy: str) -> float:
        """Current interest of (region, strategy)."""
        return float(self._interest[region.leaf_id, self._strategy_index[strategy]])

    def mean_interest(self) -> float:
        """Mean interest over all leaves and available strategies (CHIME's model selection)."""
        n = len(self._leaves)
        values = self._interest[:n][self._available[[s for s, _ in self._leaves]]]
        return float(values.mean()) if len(values) else 0.0

    def snapshot(self) -> dict[str, dict[str, list]]:
        """The partition of R and its interests now, JSON-ready, per subspace Ω_i: the leaf
        regions' bounds in Ω_i's own coordinates (``low``, ``high``: one row per region), their
        numbers of goals (``goals``) and interests (``interest``: one row per region, one column
        per strategy available on Ω_i, named in ``strategies``)."""
        snapshot = {}
        for i, name in enumerate(self._subspace_names):
            space = self.spaces[name]
            leaves = [region for s, region in self._leaves if s == i]
            columns = [j for j, ok in enumerate(self._available_lists[i]) if ok]
            ids = [region.leaf_id for region in leaves]
            snapshot[name] = {
                "strategies": [self.strategy_names[j] for j in columns],
                "low": space.denormalize(np.array([r.low for r in leaves])).tolist(),
                "high": space.denormalize(np.array([r.high for r in leaves])).tolist(),
                "goals": [len(r) for r in leaves],
                "interest": self._interest[np.ix_(ids, columns)].tolist(),
            }
        return snapshot

    # -- update ------------------------------------------------------------------------------
    def update(self, selection: Selection, competence: float, policy_length: int = 1) -> None:
        """Record an episode's competence for its goal and strategy; split the region if full."""
        strategy = self._strategy_index[selection.strategy]
        goal, values = _clip_unit(selection.goal_normalized)
        region = leaf_of(self.roots[selection.subspace], values)
        region.add(goal, competence, strategy, policy_length)
        self._refresh_one(region, strategy)
        if len(region) > max(self.config.max_points, region.next_split):
            self._split(region)

    def _split(self, region: Region) -> None:
        cfg = self.config
        cut = best_cut(region, cfg.n_cuts, cfg.min_width, cfg.window)
        if cut is None:  # too narrow to cut here: try again when the region has doubled
            region.next_split = 2 * len(region)
            return
        left, right = split_region(region, *cut, len(self.strategy_names))
        subspace_index = self._leaves[region.leaf_id][0]
        # the left child takes the parent's leaf slot, the right child a new one
        left.leaf_id = region.leaf_id
        self._leaves[left.leaf_id] = (subspace_index, left)
        self._refresh(left)
        self._add_leaf(subspace_index, right)
        region.leaf_id = -1

    # -- checkpoints -------------------------------------------------------------------------
    def state(self) -> dict:
        """The region trees, pre-order, with each leaf's data and slot (for checkpoints)."""
        trees = {name: tree_state(root) for name, root in self.roots.items()}
        return {"trees": trees, "n_leaves": len(self._leaves)}

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state` (interest values are recomputed from the restored data)."""
        self._leaves = [None] * int(state["n_leaves"])  # type: ignore[list-item]
        for i, name in enumerate(self._subspace_names):
            self.roots[name] = load_tree(
                state["trees"][name], len(self.strategy_names), self._restore_leaf(i)
            )
        for _, region in self._leaves:
            self._refresh(region)

    def _restore_leaf(self, subspace_index: int):
        """What :func:`load_tree` calls with each restored leaf: put it back in its slot."""

        def restore(region: Region) -> None:
            self._leaves[region.leaf_id] = (subspace_index, region)
            while region.leaf_id >= len(self._interest):
                self._interest = np.vstack([self._interest, np.zeros_like(self._interest)])

        return restore

    # -- selection ---------------------------------------------------------------------------
    def select(self, rng: np.random.Generator) -> Selection:
        """Choose (subspace, strategy, goal) with docs/algorithms.md §3's three modes."""
        p1, p2, _ = self.config.mode_probabilities
        u = rng.random()
        mode = 1 if u < p1 else (2 if u < p1 + p2 else 3)
        if mode != 2:
            chosen = self._pick_interesting(rng)
            if chosen is not None:
                leaf_id, strategy = chosen
                subspace_index, region = self._leaves[leaf_id]
                if mode == 1:
                    goal = region.low + rng.random(region.low.size) * (region.high - region.low)
                else:
                    goal = self._lowest_competence_goal(region, rng)
                return self._selection(subspace_index, strategy, goal, mode)
        subspace_index, strategy = self._mode2_pairs[rng.integers(len(self._mode2_pairs))]
        dim = self.spaces[self._subspace_names[subspace_index]].dim
        return self._selection(int(subspace_index), int(strategy), rng.random(dim), 2)

    def _pick_interesting(self, rng: np.random.Generator) -> tuple[int, int] | None:
        """A (leaf, strategy) among the ``top_regions`` most interesting, drawn by interest in
        the draw order of docs/design.md (:func:`draw_order`); None when their total interest
        is not positive."""
        flat = self._interest[: len(self._leaves)].ravel()
        count = _draw_order(flat, self.config.top_regions, self._top, self._cumulative)
        cumulative = self._cumulative[:count].tolist()
        total = cumulative[-1]
        if not total > 0:
            return None
        pick = bisect.bisect_right(cumulative, rng.random() * total)
        choice = int(self._top[min(pick, count - 1)])
        return divmod(choice, self._interest.shape[1])

    def _lowest_competence_goal(self, region: Region, rng: np.random.Generator) -> np.ndarray:
        worst = region.goals.data[region.lowest]
        noisy = worst + self.config.mode3_noise * rng.standard_normal(worst.size)
        return np.minimum(np.maximum(noisy, 0.0), 1.0)  # np.clip's ufuncs, fewer calls

    def _selection(self, subspace_index: int, strategy: int, goal: np.ndarray, mode: int) -> Selection:
        name = self._subspace_names[subspace_index]
        return Selection(
            subspace=name,
            strategy=self.strategy_names[strategy],
            goal=self.spaces[name].denormalize(goal),
            goal_normalized=goal,
            mode=mode,
        )


def interest_maps(goals: object) -> dict[str, InterestMap]:
    """The interest maps of a learner's goal source, by label: the source itself when it is an
    :class:`InterestMap` (label ``"R"``), the maps it lists with ``interest_maps()`` (CHIME's map
    per model of H, ``saht``'s subspace map too), none for a source without interest (random
    goals, motor babbling)."""
    if isinstance(goals, InterestMap):
        return {"R": goals}
    listed = getattr(goals, "interest_maps", None)
    return dict(listed()) if callable(listed) else {}
