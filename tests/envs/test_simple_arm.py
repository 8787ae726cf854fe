import numpy as np
import pytest

import saht
from saht.envs import SimpleArm, check_environment
from saht.envs.simple_arm import arm_lengths
from saht.errors import ConfigError, EnvironmentFailure


@pytest.mark.parametrize(
    "preset, joints, limit",
    [
        ("low_dimensional", 3, np.pi / 3),
        ("mid_dimensional", 7, np.pi / 3),
        ("high_dimensional", 50, np.pi / 12),
    ],
)
def test_presets_match_explauto(preset, joints, limit):
    env = saht.make("simple-arm", preset)
    assert env.policy_space.dim == joints
    assert np.allclose(env.policy_space.high, limit)
    assert env.lengths.sum() == pytest.approx(1.0)
    check_environment(env)


def test_forward_kinematics_known_poses():
    env = SimpleArm(n_joints=3, length_ratio=3.0, noise=0.0)
    assert np.allclose(env.execute(np.zeros(3))["hand"], [1.0, 0.0])
    lengths = arm_lengths(3, 3.0)
    expected = [lengths[0], lengths[1] + lengths[2]]  # first link along x, the rest along y
    assert np.allclose(env.forward(np.array([0.0, np.pi / 2, 0.0])), expected)


def test_noise_is_seeded():
    env = SimpleArm(n_joints=3)
    env.reset(seed=3)
    a = env.execute(np.zeros(3))["hand"]
    env.reset(seed=3)
    assert np.array_equal(a, env.execute(np.zeros(3))["hand"])
    assert not np.allclose(a, [1.0, 0.0], atol=1e-6)


def test_high_dimensional_test_set_is_in_unit_disk():
    goals = saht.make("simple-arm", "high_dimensional").test_goals()["hand"]
    assert goals.shape == (100, 2) and np.all(np.linalg.norm(goals, axis=1) <= 1.0)
    assert np.array_equal(goals, saht.make("simple-arm", "high_dimensional").test_goals()["hand"])


def test_registry_errors_name_valid_choices():
    with pytest.raises(ConfigError, match=r"valid: .*simple-arm"):
        saht.make("simple-armm")
    with pytest.raises(ConfigError, match="high_dimensional"):
        saht.make("simple-arm", "huge")
    with pytest.raises(ConfigError, match="n_joints"):
        saht.make("simple-arm", n_jionts=4)
    with pytest.raises(ConfigError, match="n_joints"):
        saht.make("simple-arm", n_joints=0)


def test_checker_catches_broken_environments(flaky_env):
    flaky_env.threshold = -1.0  # always NaN
    with pytest.raises(EnvironmentFailure, match="NaN"):
        check_environment(flaky_env)

    class WrongShape(SimpleArm):
        def execute(self, primitive):
            return {"hand": np.zeros(3)}

    with pytest.raises(EnvironmentFailure, match="shape"):
        check_environment(WrongShape(n_joints=3))

    class Unseeded(SimpleArm):
        def reset(self, seed=None):
            pass

    with pytest.raises(EnvironmentFailure, match="deterministic"):
        check_environment(Unseeded(n_joints=3))
