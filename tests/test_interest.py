import numpy as np
import pytest

from saht.core.errors import ConfigError
from saht.core.interest import InterestConfig, InterestMap, Region, Selection, progress
from saht.core.spaces import Box


def test_progress_is_change_between_halves_of_window():
    assert progress([0.0] * 10 + [1.0] * 10, 20) == pytest.approx(1.0)
    assert progress([0.5] * 30, 20) == 0.0
    assert progress([0.0, 1.0, 0.0], 20) == pytest.approx(1.0)  # last 2 values
    assert progress([0.3], 20) == 0.0


def _map(**cfg):
    space = {"s": Box("s", [0, 0], [1, 1])}
    return InterestMap(space, ["auto"], config=InterestConfig(**cfg))


def _sel(goal):
    goal = np.asarray(goal, dtype=float)
    return Selection("s", "auto", goal, goal, 1)


def test_region_splits_where_progress_differs():
    imap = _map(max_points=100, window=100)
    rng = np.random.default_rng(0)
    for t in range(101):
        x = rng.random(2)
        # competence improves over time on the left (x0 < 0.3), constant on the right
        comp = t / 100 if x[0] < 0.3 else 0.5
        imap.update(_sel(x), comp)
    root = imap.roots["s"]
    assert root.children is not None
    assert root.split_dim == 0 and abs(root.split_value - 0.3) < 0.06
    left, right = root.children
    assert len(left) + len(right) == 101
    assert imap.interest(left, "auto") > imap.interest(right, "auto")


def test_no_region_narrower_than_min_width():
    imap = _map(max_points=10, min_width=0.2)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        imap.update(_sel(rng.random(2) * 0.01), rng.random())
    for leaf in imap.leaves("s"):
        assert np.all(leaf.high - leaf.low >= 0.2 - 1e-12)


def test_goal_selection_follows_interest():
    imap = _map(max_points=20, mode_probabilities=(1.0, 0.0, 0.0))
    rng = np.random.default_rng(1)
    for t in range(400):
        x = rng.random(2)
        comp = (t % 40) / 40 if x[0] > 0.5 else 0.2  # only the right half progresses
        imap.update(_sel(x), comp)
    goals = np.array([imap.select(rng).goal for _ in range(500)])
    assert np.mean(goals[:, 0] > 0.5) > 0.9


def test_untouched_subspace_only_chosen_by_mode_2():
    spaces = {"a": Box("a", [0], [1]), "b": Box("b", [0], [1])}
    imap = InterestMap(spaces, ["auto"])
    rng = np.random.default_rng(0)
    for t in range(200):
        g = rng.random(1)
        imap.update(Selection("a", "auto", g, g, 1), (t % 10) / 10)
    picks = [imap.select(rng) for _ in range(2000)]
    b_modes = {p.mode for p in picks if p.subspace == "b"}
    assert b_modes == {2}


def test_strategy_cost_and_availability():
    spaces = {"a": Box("a", [0], [1])}
    imap = InterestMap(
        spaces,
        ["cheap", "teacher", "never"],
        costs={"teacher": 10.0},
        available={"a": ["cheap", "teacher"]},
    )
    rng = np.random.default_rng(0)
    for t in range(30):
        g = rng.random(1)
        for s in ("cheap", "teacher"):
            imap.update(Selection("a", s, g, g, 1), (t % 10) / 10)
    leaf = imap.leaves("a")[0]
    assert imap.interest(leaf, "cheap") == pytest.approx(10 * imap.interest(leaf, "teacher"))
    assert all(imap.select(rng).strategy != "never" for _ in range(500))


@pytest.mark.parametrize(
    "kwargs", [dict(window=1), dict(min_width=0.6), dict(mode_probabilities=(0.5, 0.2, 0.2))]
)
def test_bad_interest_config(kwargs):
    with pytest.raises(ConfigError):
        InterestConfig(**kwargs)


def test_clip_unit_equals_np_clip_bit_for_bit():
    from saht.core.interest import _clip_unit

    rng = np.random.default_rng(5)
    cases = [rng.random(3) * 1.4 - 0.2 for _ in range(200)]
    cases += [np.array([-0.0, 0.5]), np.array([0.0, 1.0]), np.array([np.nan, 0.2]), np.array([0.2, np.nan])]
    for goal in cases:
        clipped, values = _clip_unit(goal)
        assert clipped.tobytes() == np.clip(goal, 0.0, 1.0).tobytes()
        assert np.array(values).tobytes() == clipped.tobytes()


def test_interesting_pick_follows_the_reference_draw():
    """The map's draw in modes 1 and 3 is the reference's (saht.core.interest_reference): the first
    top_regions pairs by (interest descending, region slot, strategy), cumulative sums in that
    order, the first whose sum exceeds u·total."""
    from saht.core import interest_reference

    spaces = {"a": Box("a", [0, 0], [1, 1])}
    imap = InterestMap(spaces, ["s", "t"], config=InterestConfig(top_regions=3))
    rng = np.random.default_rng(0)
    for _ in range(400):  # grow a few leaves with different progress
        sel = imap.select(rng)
        imap.update(sel, round(float(sel.goal_normalized[0] > 0.5) * rng.random(), 1), 1)
    flat = imap._interest[: len(imap._leaves)].ravel()
    assert len(imap._leaves) > 3 and len(set(flat.tolist())) < flat.size  # several leaves, ties
    top, cumulative = interest_reference.draw_order(flat, 3)
    for seed in range(50):
        mine, reference = np.random.default_rng(seed), np.random.default_rng(seed)
        picked = imap._pick_interesting(mine)
        choice = int(top[interest_reference.pick(cumulative, reference.random())])
        assert picked == divmod(choice, imap._interest.shape[1])


def test_a_region_knows_its_lowest_competence_as_argmin_does():
    """Mode 3's lowest-competence goal, kept as episodes come: np.argmin's choice (the first
    smallest; the first NaN when there is one) without scanning the region's list each time."""
    rng = np.random.default_rng(3)
    for trial in range(200):
        region = Region(np.zeros(2), np.ones(2), 1)
        values = np.round(rng.random(int(rng.integers(1, 60))), 1)  # many ties
        if trial % 5 == 0:
            values[rng.integers(len(values))] = np.nan
        for value in values:
            region.add(rng.random(2), float(value), 0, 1)
            assert region.lowest == int(np.argmin(region.competences))
