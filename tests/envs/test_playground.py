"""Tests of ``playground``, CHIME's 2-D mobile-robot world (docs/algorithms.md §7)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import saht
from saht.envs import check_environment
from saht.envs.playground import (
    INNER_WALL,
    MAX_TRANSLATION,
    ROBOT_RADIUS,
    SPOT_RADIUS,
    WALL_THICKNESS,
    Playground,
    drive_policy,
    segment_distance,
)

NEAR_FACE = -(WALL_THICKNESS / 2 + ROBOT_RADIUS)  # robot centre touching the inner wall's left face


def run(env: Playground, policy: np.ndarray) -> dict[str, np.ndarray]:
    """Execute a complex policy; the outcomes of its whole prefix."""
    outcomes: dict[str, np.ndarray] = {}
    for primitive in policy:
        outcomes = env.execute(primitive)
    return outcomes


def push_until(env: Playground, index: int, target, tries: int = 3) -> dict[str, np.ndarray]:
    """Push object ``index`` towards ``target`` until it lies on it (closed loop, few tries)."""
    outcomes = {}
    for _ in range(tries):
        outcomes = run(env, env.push_policy(index, target))
        if math.dist(env.observe()[f"object{index}"], target) < SPOT_RADIUS / 2:
            break
    return outcomes


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.fixture
def env() -> Playground:
    return Playground()


def test_check_environment_passes(env):
    check_environment(env)
    check_environment(Playground(noise=0.1), seed=3)


def test_registered_and_config_round_trip():
    env = saht.make("playground")
    assert isinstance(env, Playground)
    assert env.reset_every == 10
    clone = Playground(**env.get_config())
    assert clone.get_config() == env.get_config()


def test_spaces(env):
    assert env.policy_space.name == "wheels" and env.policy_space.dim == 2
    assert env.subspace_names == ["robot", "object1", "object2", "reward"]
    assert env.outcome_spaces["reward"].dim == 1


def test_robot_moves_at_most_one_step_per_primitive(env):
    rng = np.random.default_rng(0)
    for primitive in env.policy_space.sample(rng, 300):
        before = env.observe()["robot"]
        after = env.execute(primitive)["robot"]
        assert np.hypot(*(after - before)) <= MAX_TRANSLATION + 1e-3


def test_free_motion_is_exact(env):
    out = env.execute([0.5, 0.5])  # turn left by π/4, drive 0.15
    step = 0.15 * np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)])
    np.testing.assert_allclose(out["robot"], np.array(env.robot_start) + step, atol=1e-9)
    assert env.robot_heading == pytest.approx(math.pi / 4)
    assert set(out) == {"robot"}


def test_inner_wall_stops_the_robot(env):
    for _ in range(3):  # aimed straight through the wall
        out = env.execute([0.0, 1.0])
    assert out["robot"][0] == pytest.approx(NEAR_FACE, abs=2e-3)
    assert out["robot"][0] < 0


def test_outer_wall_stops_the_robot(env):
    for _ in range(3):  # backwards into the left wall
        out = env.execute([0.0, -1.0])
    assert out["robot"][0] == pytest.approx(-1 + ROBOT_RADIUS, abs=2e-3)


def test_pushing_object1_moves_it_and_only_then_it_appears(env):
    out = env.execute([0.0, -0.5])  # away from object 1
    assert "object1" not in out and "object2" not in out
    start = np.array(env.object1_start)
    out = push_until(env, 1, start + [0.0, 0.3])
    assert "object1" in out and "object2" not in out
    assert np.hypot(*(out["object1"] - start)) > 0.2
    env.begin_episode()  # a new episode: object 1 has not moved in it yet
    assert "object1" not in env.execute([0.0, 0.0])


def test_reward_when_objects_are_pushed_onto_spots(env):
    assert "reward" not in env.execute([0.0, 0.1])
    out = push_until(env, 1, env.spots[0])
    assert out["reward"].tolist() == [0.5]
    out = env.execute([0.0, 0.0])
    assert out["reward"].tolist() == [0.5]  # nonzero: still present
    for waypoint in [(-0.4, -0.25), (-0.3, -0.75), (0.3, -0.75)]:  # around the inner wall
        run(env, env.policy_to(waypoint))
    out = push_until(env, 2, env.spots[1])
    assert out["reward"].tolist() == [1.0]
    assert env.observe()["reward"].tolist() == [1.0]


def test_reward_present_when_it_changed_to_zero(env):
    push_until(env, 1, env.spots[0])
    env.begin_episode()
    start = env.observe()["object1"]
    out = push_until(env, 1, start + np.array([0.0, 0.3]))
    assert out["reward"].tolist() == [0.0]


def test_observe_returns_every_observable(env):
    state = env.observe()
    assert list(state) == ["robot", "object1", "object2", "reward"]
    np.testing.assert_array_equal(state["robot"], env.robot_start)
    np.testing.assert_array_equal(state["object2"], env.object2_start)
    assert state["reward"].tolist() == [0.0]


def test_same_seed_same_outcomes_bit_for_bit():
    rng = np.random.default_rng(1)
    policy = rng.uniform(-1, 1, (40, 2))
    runs = []
    for _ in range(2):
        env = Playground(noise=0.05)
        env.reset(seed=7)
        runs.append([env.execute(p) for p in policy])
    assert all(same(a, b) for a, b in zip(*runs, strict=True))
    env.reset(seed=8)
    assert not all(same(a, env.execute(p)) for a, p in zip(runs[0], policy, strict=True))


def test_reset_restores_the_start_state_exactly(env):
    first = env.observe()
    rng = np.random.default_rng(2)
    policy = np.concatenate([env.push_policy(1, env.spots[0]), rng.uniform(-1, 1, (20, 2))])
    before = [env.execute(p) for p in policy]
    env.reset()
    assert same(env.observe(), first)
    assert env.robot_heading == env.robot_start_heading
    assert all(same(a, env.execute(p)) for a, p in zip(before, policy, strict=True))


def test_segment_blocked(env):
    assert env.segment_blocked((-0.5, 0.0), (0.5, 0.0))
    assert env.segment_blocked((-0.5, 0.0), (-0.09, 0.0), radius=0.1)
    assert not env.segment_blocked((-0.5, 0.0), (-0.09, 0.0))
    assert not env.segment_blocked((-0.5, 0.7), (0.5, 0.7))
    assert env.segment_blocked((-0.5, 0.0), (-0.98, 0.0))  # into the outer wall
    assert segment_distance((-1, 0), (1, 0), *INNER_WALL) == 0.0


def test_drive_policy_reaches_target_in_steps_of_at_most_max_translation(env):
    policy, heading = drive_policy((0.0, 0.0), 0.0, (-0.7, 0.1))
    assert abs(heading) < 0.2  # it faces away from the target
    assert len(policy) == 3 and np.all(np.abs(policy) <= 1)
    assert policy[0, 1] < 0  # the target is behind: it drives backwards
    moved = Playground(robot_start=(-0.5, -0.7), object1_start=(-0.3, 0.6))
    target = (-0.9, -0.6)
    run(moved, moved.policy_to(target))
    np.testing.assert_allclose(moved.observe()["robot"], target, atol=1e-9)


def test_test_sets(env):
    goals = env.test_goals()
    assert list(goals) == ["robot", "robot-behind-obstacle", "object1", "reward"]
    for name in ("robot", "robot-behind-obstacle", "object1"):
        assert goals[name].shape == (env.n_test_goals, 2)
    assert goals["reward"].shape == (env.n_reward_goals, 1)
    assert set(goals["reward"].ravel()) == {0.5, 1.0}
    assert env.test_set_subspace("robot-behind-obstacle") == "robot"
    assert env.test_set_subspace("object1") == "object1"
    start = np.array(env.robot_start)
    for goal in goals["robot-behind-obstacle"]:
        assert goal[0] > 0  # far side of the inner wall (the robot starts at x < 0)
        assert np.hypot(*(goal - start)) > MAX_TRANSLATION
        assert env.segment_blocked(start, goal)
    assert all(env.is_free(g, ROBOT_RADIUS) for g in goals["robot"])
    assert (goals["robot"][:, 0] > 0).any() and (goals["robot"][:, 0] < 0).any()


def test_test_sets_are_fixed():
    env = Playground()
    env.reset(seed=123)
    other = Playground()
    a, b = env.test_goals(), other.test_goals()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    c = Playground(test_set_seed=1).test_goals()
    assert not np.array_equal(a["robot"], c["robot"])


def test_behind_obstacle_goal_is_reachable_around_the_wall(env):
    goal = env.test_goals()["robot-behind-obstacle"][0]
    for waypoint in [(-0.3, 0.65), (0.3, 0.65), goal]:
        run(env, env.policy_to(waypoint))
    assert np.hypot(*(env.observe()["robot"] - goal)) < 0.05


@pytest.mark.parametrize(
    "kwargs",
    [
        {"reset_every": 0},
        {"reset_every": 2.5},
        {"noise": -0.1},
        {"n_test_goals": 0},
        {"n_reward_goals": True},
        {"test_set_seed": "zero"},
        {"physics_steps": 0},
        {"robot_mass": 0.0},
        {"object_mass": float("nan")},
        {"floor_friction": -1.0},
        {"move_threshold": 0.0},
        {"robot_start": (0.0, 0.0)},
        {"robot_start": (1.0, 0.0)},
        {"robot_start": (1.0,)},
        {"object1_start": (-0.5, 0.05)},
        {"object2_start": (0.0, 2.0)},
        {"spots": ()},
        {"spots": ((0.0, 0.0),)},
        {"spots": 3},
        {"robot_start_heading": float("inf")},
    ],
)
def test_bad_constructor_values_raise(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        Playground(**kwargs)
