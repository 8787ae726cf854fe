"""The contextual episodic memory: the fast look-up agrees with the brute-force reference, the
context is kept per prefix, checkpoints round-trip, and a plain memory is unchanged."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saht.core.memory import EpisodicMemory
from saht.core.memory_reference import contextual_best_point
from saht.core.spaces import Box

POLICY = Box("wheels", [-1.0, -1.0], [1.0, 1.0])
OUTCOMES = {"robot": Box("robot", [-1.0, -1.0], [1.0, 1.0]), "reward": Box("reward", [0.0], [1.0])}
CONTEXT = Box("context", [-1.0, -1.0, -2.0], [1.0, 1.0, 2.0])
RELATIVE = Box("robot", [-2.0, -2.0], [2.0, 2.0])


def _ahead_left(outcome, context):
    """A robot's position in the frame of its start (x, y, heading angle), broadcasting."""
    outcome, context = np.asarray(outcome, dtype=float), np.asarray(context, dtype=float)
    dx, dy = outcome[..., 0] - context[..., 0], outcome[..., 1] - context[..., 1]
    cos, sin = np.cos(context[..., 2]), np.sin(context[..., 2])
    return np.stack([cos * dx + sin * dy, cos * dy - sin * dx], axis=-1)


FRAMES = {"robot": (RELATIVE, _ahead_left)}


def _memory(rng, episodes, n_max, weight, grid=0.0, relative=False):
    frames = FRAMES if relative else None
    memory = EpisodicMemory(
        POLICY, OUTCOMES, n_max, context_space=CONTEXT, context_weight=weight, context_frames=frames
    )
    memory.raw = {name: [] for name in OUTCOMES}  # the raw outcomes, in insertion order
    for _ in range(episodes):
        n = int(rng.integers(1, n_max + 1))
        policy = rng.uniform(-1, 1, (n, 2))
        start = rng.uniform(CONTEXT.low, CONTEXT.high)
        outcomes, contexts = [], []
        for _ in range(n):
            point = rng.uniform(-1, 1, 2)
            if grid:  # ties: outcomes and contexts on a coarse lattice
                point, start = np.round(point / grid) * grid, np.round(start / grid) * grid
            step = {"robot": point}
            if rng.random() < 0.5:
                step["reward"] = rng.uniform(0, 1, 1)
            outcomes.append(step)
            for name, value in step.items():
                memory.raw[name].append(value)
            contexts.append(rng.uniform(CONTEXT.low, CONTEXT.high))
        memory.add(policy, outcomes, context=start, prefix_contexts=contexts)
    return memory


def _reference(memory, subspace, goal, context, gamma, k, max_length):
    sub = memory._subspaces[subspace]
    points = sub.point_ids.data
    outcomes = np.array(memory.raw[subspace]).reshape(len(points), sub.space.dim)
    starts = np.array([memory.point_start_context(p) for p in points]).reshape(len(points), CONTEXT.dim)
    boxes = (sub.space.low, sub.space.high, CONTEXT.low, CONTEXT.high)
    frame = None
    if subspace in memory.relative_subspaces:
        frame = (RELATIVE.low, RELATIVE.high, _ahead_left)
    found = contextual_best_point(
        outcomes,
        starts,
        memory.point_lengths(points),
        boxes,
        goal,
        context,
        memory.context_weight,
        gamma,
        k,
        max_length,
        frame,
    )
    return None if found is None else (int(points[found[0]]), found[1])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    episodes=st.integers(0, 400),
    weight=st.sampled_from([0.0, 0.5, 1.0, 3.0]),
    gamma=st.sampled_from([1.0, 1.2]),
    max_length=st.sampled_from([None, 1, 3]),
    grid=st.sampled_from([0.0, 0.5]),
    relative=st.booleans(),
)
def test_fast_lookup_agrees_with_reference(seed, episodes, weight, gamma, max_length, grid, relative):
    rng = np.random.default_rng(seed)
    memory = _memory(rng, episodes, 4, weight, grid, relative)
    for _ in range(5):
        subspace = "robot" if rng.random() < 0.7 else "reward"
        goal = OUTCOMES[subspace].sample(rng)
        context = rng.uniform(CONTEXT.low, CONTEXT.high)
        if grid:
            context = np.round(context / grid) * grid
        fast = memory.best_point(subspace, goal, gamma, 10, max_length, context=context)
        reference = _reference(memory, subspace, goal, context, gamma, 10, max_length)
        if reference is None:
            assert fast is None
        else:
            assert fast[0] == reference[0]
            assert fast[1] == pytest.approx(reference[1], rel=1e-12, abs=1e-15)


def test_outcomes_from_the_current_context_win_over_nearer_outcomes_from_elsewhere():
    memory = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT, context_weight=1.0)
    here, there = np.array([0.0, 0.0, 0.0]), np.array([0.9, 0.9, 1.8])
    memory.add(np.array([[0.1, 0.1]]), [{"robot": np.array([0.5, 0.5])}], here, [here])
    memory.add(np.array([[0.2, 0.2]]), [{"robot": np.array([0.45, 0.45])}], there, [there])
    goal = np.array([0.45, 0.45])
    assert np.array_equal(memory.best_policy("robot", goal, context=here), [[0.1, 0.1]])
    assert np.array_equal(memory.best_policy("robot", goal, context=there), [[0.2, 0.2]])
    zero = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT, context_weight=0.0)
    zero.add(np.array([[0.1, 0.1]]), [{"robot": np.array([0.5, 0.5])}], here, [here])
    zero.add(np.array([[0.2, 0.2]]), [{"robot": np.array([0.45, 0.45])}], there, [there])
    assert np.array_equal(zero.best_policy("robot", goal, context=here), [[0.2, 0.2]])  # w = 0: no context


def test_a_relative_memory_recalls_a_move_learnt_from_another_start():
    """context=relative: a move stored from one start is the recall for the same move (in the
    start's frame) from another start, where the plain contextual rule recalls the policy whose
    absolute outcome is nearest."""
    here, there = np.array([0.0, 0.0, 0.0]), np.array([-0.5, 0.5, np.pi / 2])
    stored = [
        (np.array([[0.1, 0.1]]), np.array([0.3, 0.0]), here),  # 0.3 ahead of `here`
        (np.array([[0.2, 0.2]]), np.array([0.0, 0.75]), here),  # absolutely nearest the goal below
    ]
    goal = there[:2] + np.array([0.0, 0.3])  # 0.3 ahead of `there` (facing +y)
    relative = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT, context_frames=FRAMES)
    absolute = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT)
    for memory in (relative, absolute):
        for policy, outcome, start in stored:
            memory.add(policy, [{"robot": outcome}], start, [start])
    assert relative.relative_subspaces == ("robot",) and absolute.relative_subspaces == ()
    assert np.array_equal(relative.best_policy("robot", goal, context=there), [[0.1, 0.1]])
    assert np.array_equal(absolute.best_policy("robot", goal, context=there), [[0.2, 0.2]])
    copy = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT, context_frames=FRAMES)
    copy.load_state(relative.state())
    assert np.array_equal(copy.best_policy("robot", goal, context=there), [[0.1, 0.1]])


def test_relative_frames_need_a_context_and_known_subspaces():
    with pytest.raises(ValueError, match="need a contextual memory"):
        EpisodicMemory(POLICY, OUTCOMES, 1, context_frames=FRAMES)
    with pytest.raises(ValueError, match="unknown outcome subspaces: ghost"):
        EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT, context_frames={"ghost": FRAMES["robot"]})


def test_each_prefix_keeps_its_start_and_end_context():
    memory = EpisodicMemory(POLICY, OUTCOMES, 3, context_space=CONTEXT)
    start = np.array([0.1, 0.2, 0.3])
    ends = [np.array([0.0, 0.0, float(k)]) for k in range(3)]
    outcomes = [{"robot": np.array([0.1 * k, 0.0])} for k in range(3)]
    memory.add(np.zeros((3, 2)), outcomes, start, ends)
    assert [memory.point_start_context(p).tolist() for p in range(3)] == [start.tolist()] * 3
    assert [memory.point_end_context(p)[2] for p in range(3)] == [0.0, 1.0, 2.0]


def test_batched_lookup_equals_one_by_one_and_checkpoint_round_trips():
    rng = np.random.default_rng(3)
    memory = _memory(rng, 300, 3, 1.0)
    goals = rng.uniform(-1, 1, (20, 2))
    contexts = rng.uniform(CONTEXT.low, CONTEXT.high, (20, 3))
    batch = memory.best_policies("robot", goals, 1.2, 10, 2, contexts=contexts)
    single = [
        memory.best_policy("robot", g, 1.2, 10, 2, context=c) for g, c in zip(goals, contexts, strict=True)
    ]
    assert all(np.array_equal(a, b) for a, b in zip(batch, single, strict=True))
    copy = EpisodicMemory(POLICY, OUTCOMES, 3, context_space=CONTEXT)
    copy.load_state(memory.state())
    again = copy.best_policies("robot", goals, 1.2, 10, 2, contexts=contexts)
    assert all(np.array_equal(a, b) for a, b in zip(batch, again, strict=True))


def test_a_contextual_memory_needs_contexts_and_a_plain_one_refuses_them():
    contextual = EpisodicMemory(POLICY, OUTCOMES, 1, context_space=CONTEXT)
    with pytest.raises(ValueError, match="start and prefix contexts"):
        contextual.add(np.zeros((1, 2)), [{"robot": np.zeros(2)}])
    contextual.add(np.zeros((1, 2)), [{"robot": np.zeros(2)}], np.zeros(3), [np.zeros(3)])
    with pytest.raises(ValueError, match="need the context"):
        contextual.best_policy("robot", np.zeros(2))
    plain = EpisodicMemory(POLICY, OUTCOMES, 1)
    with pytest.raises(ValueError, match="takes no context"):
        plain.add(np.zeros((1, 2)), [{"robot": np.zeros(2)}], context=np.zeros(3))
    assert "contexts" not in plain.state() and "contexts" in contextual.state()
