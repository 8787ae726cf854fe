"""Tests of ``yumi-table``: URDF kinematics, tracking, contact and objects, outcomes, teachers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import saht
from saht.envs import check_environment
from saht.envs.yumi.kinematics import joint_table, load_right_arm
from saht.envs.yumi import SUBSPACES, YumiTable

PRESS_LIFT = [0.0] * 6 + [1.0, 1.0, 0.0]  # shape weights of a press: lift, come down late


def primitive(x: float, y: float, z: float, weights=(0.0,) * 9) -> np.ndarray:
    return np.array([x, y, z, *weights], dtype=float)


@pytest.fixture(scope="module")
def env() -> YumiTable:
    return YumiTable()


@pytest.fixture()
def fresh(env: YumiTable) -> YumiTable:
    env.reset(seed=0)
    env.begin_episode()
    return env


# ----------------------------------------------------------------------------- kinematics
def reference_tip(q: np.ndarray) -> np.ndarray:
    """Independent FK: compose the JSON joint table's transforms one joint at a time."""
    table = joint_table()

    def transform(xyz, rpy) -> np.ndarray:
        out = np.eye(4)
        out[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF fixed-axis r, p, y
        out[:3, 3] = xyz
        return out

    pose = np.eye(4)
    for link in table["base"]:
        pose = pose @ transform(link["xyz"], link["rpy"])
    for joint, angle in zip(table["joints"], q, strict=True):
        pose = pose @ transform(joint["xyz"], joint["rpy"])
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_rotvec(np.asarray(joint["axis"]) * angle).as_matrix()
        pose = pose @ turn
    return (pose @ np.append(table["tool"]["xyz"], 1.0))[:3]


def test_joint_table_holds_the_urdf_numbers():
    table = joint_table()
    names = [j["name"] for j in table["joints"]]
    assert names == [f"yumi_joint_{i}_r" for i in (1, 2, 7, 3, 4, 5, 6)]
    first = table["joints"][0]  # spot check against yumi.urdf
    assert first["xyz"] == [0.05355, -0.0725, 0.41492]
    assert first["rpy"] == [-0.9795, -0.5682, -2.3155]
    assert table["joints"][4]["lower"] == -5.06145483078
    assert table["base"][0]["xyz"] == [0.0, 0.0, 0.1]
    assert table["tool"]["xyz"] == [0.0, 0.0, 0.13]
    json.dumps(table)


def test_license_ships_with_the_numbers():
    from importlib import resources

    text = resources.files("saht").joinpath("data", "YUMI-LICENSE.txt").read_text()
    assert "Robert Krug & Todor Stoyanov" in text and "Redistribution" in text


def test_forward_kinematics_matches_independent_chain():
    arm = load_right_arm()
    rng = np.random.default_rng(3)
    poses = np.vstack([np.zeros(7), arm.lower, arm.upper, rng.uniform(arm.lower, arm.upper, (20, 7))])
    batched = arm.forward_kinematics(poses)
    for q, tip in zip(poses, batched, strict=True):
        np.testing.assert_allclose(tip, reference_tip(q), atol=1e-12)
        np.testing.assert_allclose(arm.forward_kinematics(q), tip, atol=1e-12)


def test_jacobian_matches_finite_differences(env: YumiTable):
    q = np.random.default_rng(4).uniform(env.arm.lower, env.arm.upper, 7)
    jac, tip = env.jacobian(q)
    eps = 1e-6
    numeric = np.stack([(env.forward_kinematics(q + eps * e) - tip) / eps for e in np.eye(7)], axis=1)
    np.testing.assert_allclose(jac, numeric, atol=1e-5)


def test_start_pose_is_above_the_play_area_centre(env: YumiTable):
    centre = (np.array(env.play_low) + np.array(env.play_high)) / 2
    np.testing.assert_allclose(env.tip[:2], centre, atol=1e-3)
    assert env.tip[2] == pytest.approx(env.table_height + 0.1, abs=1e-3)


def test_reach_map_agrees_with_ik(env: YumiTable):
    rng = np.random.default_rng(5)
    targets = np.column_stack(
        [rng.uniform(0.25, 0.55, 30), rng.uniform(-0.45, 0.15, 30), rng.uniform(0.10, 0.35, 30)]
    )
    np.testing.assert_allclose(env.reach_map.project(targets), targets, atol=3e-3)
    far = np.array([[1.5, 0.0, 0.3]])  # out of reach: the tip goes as far as it can
    reached = env.reach_map.project(far)
    assert np.linalg.norm(reached - far) > 0.5
    _, best = env.arm.solve_ik(far[0], env.reach_map.joints_at(reached)[0], iterations=30)
    assert np.linalg.norm(reached[0] - far[0]) < np.linalg.norm(best - far[0]) + 0.02


# ----------------------------------------------------------------------------- tracking
def test_joint_limits_respected_during_tracking():
    dls = YumiTable(tracking="dls")
    state = dls.start_state()
    rng = np.random.default_rng(6)
    for p in dls.policy_space.sample(rng, 3):
        weights = p[3:].reshape(3, 3)
        path = dls.dmp.rollout(state.tip, p[:3], weights)
        joints = dls.arm.track(path, state.joints)
        assert np.all(joints >= dls.arm.lower) and np.all(joints <= dls.arm.upper)
        dls.step(state, p)
    nodes = dls.reach_map._joints
    assert np.all(nodes >= dls.arm.lower) and np.all(nodes <= dls.arm.upper)


def test_map_tracking_follows_dls_tracking(env: YumiTable):
    dls = YumiTable(tracking="dls")
    for p in [primitive(0.30, -0.30, 0.105), primitive(0.50, 0.0, 0.25, [0.5] * 9)]:
        fast = env.step(env.start_state(), p)
        exact = dls.step(dls.start_state(), p)
        assert np.abs(fast - exact).max() < 0.01


def test_fast_forms_match_the_plain_ones_bit_for_bit(env: YumiTable):
    """The hot path's forms (reach map in the axis-by-point layout, packed DMP rollout, merged
    clips, column-wise can_touch) give exactly the numbers of the plain numpy formulations."""
    rng = np.random.default_rng(12)
    rm = env.reach_map
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    points = rng.uniform(rm.low - 0.1, rm.high + 0.1, (500, 3))
    points[::7, 2] = rm.high[2]  # the far face: cells clamped to the last one
    u = (np.clip(points, rm.low, rm.high) - rm.low) / rm.spacing
    cell = np.minimum(u.astype(int), rm.shape - 2)
    frac = u - cell
    index = (cell @ rm._strides)[:, None] + rm._corner_offsets
    w = np.where(corners[None], frac[:, None, :], 1.0 - frac[:, None, :]).prod(axis=2)
    assert np.array_equal(rm.project(points), np.einsum("mc,mcd->md", w, rm._tips[index]))
    assert np.array_equal(rm.joints_at(points), np.einsum("mc,mcd->md", w, rm._joints[index]))
    state = env.start_state()
    for p in np.vstack([env.policy_space.sample(rng, 50), env.policy_space.low, env.policy_space.high]):
        weights = p[3:].reshape(3, env.dmp.n_basis)
        # the plain form sums over the basis in einsum's order for C-ordered operands (a BLAS
        # product's order may vary by CPU; einsum's follows the operands' layout, fixed here)
        rhs = np.ascontiguousarray(np.vstack([state.tip, p[:3], weights.T]))
        path = np.einsum("sk,kd->sd", env.dmp.response, rhs)
        assert np.array_equal(env.dmp.rollout(state.tip, p[:3], weights), path)
        tips = rm.project(np.clip(path, *env._workspace))
        tips[:, 2] = np.maximum(tips[:, 2], env.table_height)
        assert np.array_equal(env.tip_path(state, p)[0], tips)
    xy = rng.uniform(0.1, 0.75, (400, 2)) - [0.0, 0.4]
    one_by_one = np.concatenate([env.solver.can_touch(point) for point in xy])
    assert np.array_equal(env.solver.can_touch(xy), one_by_one)


def test_tip_never_goes_below_the_table(env: YumiTable):
    rng = np.random.default_rng(7)
    state = env.start_state()
    low_goals = env.policy_space.sample(rng, 200)
    low_goals[:100, 2] = env.goal_low[2]  # aim under the table
    for p in low_goals:
        path = env.step(state, p)
        assert path[:, 2].min() >= env.table_height


def test_unreachable_goal_goes_as_far_as_it_can(env: YumiTable):
    state = env.start_state()
    env.step(state, primitive(0.70, -0.60, 0.40))
    shoulder = np.array([0.118, -0.125, 0.578])
    assert np.linalg.norm(state.tip - shoulder) > 0.55  # stretched out towards the goal
    assert np.linalg.norm(state.tip - [0.70, -0.60, 0.40]) > 0.05


# ----------------------------------------------------------------------------- objects
def test_touching_elsewhere_leaves_objects(fresh: YumiTable):
    out = fresh.execute(primitive(0.25, 0.15, 0.105))
    assert set(out) == {"touch"}
    np.testing.assert_allclose(out["touch"], [0.25, 0.15], atol=1e-3)
    np.testing.assert_array_equal(fresh.objects, [fresh.object1_start, fresh.object2_start])


def test_passing_above_an_object_leaves_it(fresh: YumiTable):
    start = fresh.objects
    fresh.execute(primitive(0.25, -0.45, 0.20))  # straight over object 1, 0.1 m up
    out = fresh.execute(primitive(0.45, -0.05, 0.12))  # hover just above object 2
    assert out == {}
    np.testing.assert_array_equal(fresh.objects, start)


def test_press_then_drag_moves_the_object(fresh: YumiTable):
    out = fresh.execute(primitive(0.35, -0.25, 0.105, PRESS_LIFT))
    assert set(out) == {"touch"}  # a clean press holds it without moving it
    out = fresh.execute(primitive(0.50, -0.40, 0.09))
    assert set(out) == {"touch", "object1", "sound1"}
    np.testing.assert_allclose(out["object1"], [0.50, -0.40], atol=2e-3)
    np.testing.assert_allclose(fresh.objects[1], fresh.object2_start)
    lift = fresh.execute(primitive(0.50, -0.40, 0.30))  # lift straight up: object 1 stays
    np.testing.assert_allclose(lift["object1"], out["object1"], atol=1e-5)
    in_air = fresh.objects
    fresh.execute(primitive(0.30, 0.10, 0.30))  # and moving in the air leaves it
    np.testing.assert_array_equal(fresh.objects, in_air)


def test_held_object_stops_at_the_other(fresh: YumiTable):
    fresh.execute(primitive(0.35, -0.25, 0.105, PRESS_LIFT))
    out = fresh.execute(primitive(0.55, 0.15, 0.09))  # straight through object 2
    gap = np.linalg.norm(fresh.objects[0] - fresh.objects[1])
    assert gap >= 2 * fresh.object_radius
    assert gap < 2 * fresh.object_radius + 0.02
    assert "object2" not in out
    np.testing.assert_allclose(fresh.objects[1], fresh.object2_start)


def test_objects_stay_in_the_play_area(fresh: YumiTable):
    fresh.execute(primitive(0.35, -0.25, 0.105, PRESS_LIFT))
    fresh.execute(primitive(0.10, -0.25, 0.05))
    assert fresh.objects[0][0] == pytest.approx(fresh.play_low[0])


def test_both_objects_make_sound2(fresh: YumiTable):
    steps = [
        primitive(0.35, -0.25, 0.105, PRESS_LIFT),
        primitive(0.30, -0.40, 0.09),
        primitive(0.45, -0.05, 0.105, PRESS_LIFT),
    ]
    outs = [fresh.execute(p) for p in steps]
    assert "sound2" not in outs[-1] and "object2" not in outs[-1]
    out = fresh.execute(primitive(0.55, 0.10, 0.09))
    assert set(out) == set(SUBSPACES)
    expected = fresh.sounds.sound2(out["object1"], out["object2"])
    np.testing.assert_allclose(out["sound2"], expected)


# ----------------------------------------------------------------------------- outcomes
def test_absent_outcomes_are_absent(fresh: YumiTable):
    assert fresh.execute(primitive(0.40, -0.10, 0.30)) == {}
    out = fresh.execute(primitive(0.40, -0.10, 0.105))
    assert set(out) == {"touch"}


@pytest.mark.parametrize("scope, touched_after_hover", [("primitive", False), ("episode", True)])
def test_touch_is_sensed_in_the_latest_primitive(scope: str, touched_after_hover: bool):
    env = YumiTable(touch_scope=scope)
    env.reset(seed=0)
    env.begin_episode()
    first = env.execute(primitive(0.25, 0.15, 0.105))
    env.execute(primitive(0.30, 0.10, 0.30))  # up into the air
    hover = env.execute(primitive(0.40, -0.10, 0.30))  # a primitive that touches nothing
    assert ("touch" in hover) == touched_after_hover
    if touched_after_hover:
        np.testing.assert_array_equal(hover["touch"], first["touch"])


def test_outcomes_are_relative_to_the_episode(fresh: YumiTable):
    fresh.execute(primitive(0.35, -0.25, 0.105, PRESS_LIFT))
    fresh.execute(primitive(0.50, -0.40, 0.09))
    fresh.execute(primitive(0.50, -0.40, 0.30))
    fresh.begin_episode()  # same world, new episode: nothing has happened yet
    assert fresh.execute(primitive(0.40, -0.10, 0.30)) == {}
    state = fresh.observe()  # the observables are there whether or not anything happened
    assert list(state) == list(SUBSPACES)
    np.testing.assert_allclose(state["object1"], [0.50, -0.40], atol=2e-3)


def test_observe_covers_every_subspace_with_the_sounds_of_the_placement(fresh: YumiTable):
    """CHIME's observables: tip (x, y), both object centres, and the sounds their placement makes."""
    state = fresh.observe()
    assert list(state) == list(fresh.outcome_spaces)
    for name, value in state.items():
        assert value.shape == (fresh.outcome_spaces[name].dim,) and np.isfinite(value).all()
    np.testing.assert_allclose(state["touch"], fresh.tip[:2])
    np.testing.assert_allclose(state["sound1"], fresh.sounds.sound1(fresh.objects[0]))
    np.testing.assert_allclose(state["sound2"], fresh.sounds.sound2(*fresh.objects))
    fresh.execute(primitive(0.35, -0.25, 0.105, PRESS_LIFT))  # press on object 1, then drag it
    moved = fresh.execute(primitive(0.50, -0.40, 0.09))
    after = fresh.observe()
    for name in ("object1", "sound1"):  # what moved is observed as the outcome says
        np.testing.assert_allclose(after[name], moved[name])
    assert "sound2" not in moved  # object 2 did not move: no chord yet, but the placement sounds
    np.testing.assert_allclose(after["sound2"], fresh.sounds.sound2(*fresh.objects))
    assert not np.allclose(after["sound1"], state["sound1"])
    np.testing.assert_array_equal(after["object2"], state["object2"])


def test_sound_maps_invert(env: YumiTable):
    sound = np.array([0.3, 0.7])
    np.testing.assert_allclose(env.sounds.sound1(env.sounds.sound1_inverse(sound)), sound)
    p1 = np.array([0.3, -0.2])
    for v in env.sounds.sound2_offsets(np.array([0.4, 0.25])):
        np.testing.assert_allclose(env.sounds.sound2(p1, p1 + v), [0.4, 0.25], atol=1e-12)


def test_determinism_given_seed():
    noisy = YumiTable(noise=0.01)
    policy = noisy.policy_space.sample(np.random.default_rng(8), 10)

    def outcomes(seed: int) -> list:
        noisy.reset(seed=seed)
        noisy.begin_episode()
        return [{k: v.tolist() for k, v in noisy.execute(p).items()} for p in policy]

    assert outcomes(1) == outcomes(1)
    assert outcomes(1) != outcomes(2)


# ----------------------------------------------------------------------------- teachers
def replay(env: YumiTable, policy: np.ndarray) -> dict:
    env.reset(seed=0)
    env.begin_episode()
    for p in policy:
        out = env.execute(p)
    return out


@pytest.mark.parametrize("subspace", SUBSPACES)
def test_policy_demonstrations_replay(env: YumiTable, subspace: str):
    demos = env.policy_demonstrations(subspace, 4, seed=11)
    assert len(demos) == 4
    lengths = {"touch": 1, "object1": 2, "object2": 2, "sound1": 2, "sound2": 4}
    for policy, outcome in demos:
        assert policy.shape == (lengths[subspace], 12)
        assert all(env.policy_space.contains(p) for p in policy)
        np.testing.assert_array_equal(replay(env, policy)[subspace], outcome)
    again = env.policy_demonstrations(subspace, 4, seed=11)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(demos, again, strict=True))


@pytest.mark.parametrize("subspace", ["object1", "object2", "sound1", "sound2"])
def test_procedure_demonstrations_replay(env: YumiTable, subspace: str):
    demos = env.procedure_demonstrations(subspace, 3, seed=12)
    assert len(demos) == 3
    for procedure, outcome in demos:
        assert len(procedure) == 2
        policies = []
        for part, goal in procedure:
            solution = env.solver.solve(part, goal)  # the part's policy, from a fresh reset
            np.testing.assert_allclose(solution[2][part], goal, atol=1e-3)
            policies.append(solution[0])
        reached = replay(env, np.vstack(policies))[subspace]
        np.testing.assert_allclose(reached, outcome, atol=1e-9)
        space = env.outcome_spaces[subspace]
        assert space.distance(outcome, outcome) == 0
    names = [tuple(name for name, _ in proc) for proc, _ in demos]
    expected = ("object1", "object2") if subspace == "sound2" else ("touch", "touch")
    assert set(names) == {expected}


def test_bad_subspace_names(env: YumiTable):
    with pytest.raises(ValueError, match="objet1"):
        env.policy_demonstrations("objet1", 2, seed=0)
    with pytest.raises(ValueError, match="touch"):
        env.procedure_demonstrations("touch", 2, seed=0)
    with pytest.raises(ValueError):
        env.procedure_demonstrations("sound3", 2, seed=0)


def test_test_goals_stable_and_reachable(env: YumiTable):
    goals = env.test_goals()
    assert list(goals) == list(SUBSPACES)
    other = YumiTable(n_test_goals=50).test_goals()
    for name, points in goals.items():
        assert points.shape == (env.n_test_goals, 2)
        np.testing.assert_array_equal(points, other[name])
        space = env.outcome_spaces[name]
        assert np.all(points >= space.low) and np.all(points <= space.high)
        for goal in points[:3]:
            solution = env.solver.solve(name, goal)
            assert space.distance(solution[2][name], goal) <= env.solver_tolerance
    assert not np.array_equal(YumiTable(test_set_seed=1).test_goals()["touch"], goals["touch"])


# ----------------------------------------------------------------------------- contract
def test_check_environment_passes(env: YumiTable):
    check_environment(env)


def test_registered_and_configurable():
    env = saht.make("yumi-table")
    assert isinstance(env, YumiTable)
    config = env.get_config()
    json.dumps(config)
    assert config["object1_start"] == (0.35, -0.25) and config["noise"] == 0.0
    assert YumiTable(**config).get_config() == config
    assert env.policy_space.name == "dmp" and env.policy_space.dim == 12
    assert env.subspace_names == list(SUBSPACES)
    assert env.reset_every == 1 and env.max_policy_length == 4


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"noise": -1.0}, "noise"),
        ({"object_radius": 0.0}, "object_radius"),
        ({"tracking": "mujoco"}, "tracking"),
        ({"touch_scope": "forever"}, "touch_scope"),
        ({"n_steps": 1}, "n_steps"),
        ({"object1_start": (0.9, 0.0)}, "object1_start"),
        ({"start_joints": (0.0,)}, "start_joints"),
        ({"n_test_goals": 0}, "n_test_goals"),
    ],
)
def test_bad_parameters_are_named(kwargs: dict, name: str):
    with pytest.raises(ValueError, match=name):
        YumiTable(**kwargs)


def test_bad_primitive_shape(fresh: YumiTable):
    with pytest.raises(ValueError, match="shape"):
        fresh.execute(np.zeros(5))
