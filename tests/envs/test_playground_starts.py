"""The playground's start regimes, its push test set and the declared contexts of the worlds."""

import numpy as np
import pytest

import saht
from saht.envs.checker import check_environment


def test_the_reset_regime_starts_where_it_always_did():
    env = saht.make("playground")
    env.reset(seed=4)
    assert env.context().tolist() == [-0.5, 0.0, 1.0, 0.0, -0.3, 0.2, 0.5, -0.3]
    assert "object1-push" not in env.test_goals()


def test_random_starts_follow_the_reset_seed_at_training_and_the_test_stream_at_test():
    env = saht.make("playground", start_regime="random")
    env.reset(seed=5)
    first = env.context()
    env.reset(seed=5)
    assert np.array_equal(first, env.context())
    env.reset(seed=6)
    assert not np.array_equal(first, env.context())
    env.reset_for_test("robot", 3, 7)
    test_start = env.context()
    env.reset_for_test("robot", 3, 99)  # another run's seed: the same test start
    assert np.array_equal(test_start, env.context())
    env.reset_for_test("robot", 4, 7)
    assert not np.array_equal(test_start, env.context())
    assert env.is_free(test_start[:2])
    check_environment(env)


def test_push_goals_start_object1_at_its_own_place_and_end_a_push_away():
    env = saht.make("playground", push_goals=True)
    goals = env.test_goals()["object1-push"]
    assert goals.shape == (env.n_test_goals, 2)
    assert env.test_set_subspace("object1-push") == "object1"
    for index in range(5):
        env.reset_for_test("object1-push", index, 0)
        start = env.context()[4:6]
        assert 0.1 - 1e-9 <= np.linalg.norm(goals[index] - start) <= 0.4 + 1e-9
        assert env.context()[:2].tolist() == [-0.5, 0.0]  # the robot at its start
    with pytest.raises(ValueError, match="start_regime"):
        saht.make("playground", start_regime="anywhere")


def test_the_yumi_table_can_show_chime_the_tips_height():
    from saht.learners.registry import make_learner

    env = saht.make("yumi-table", touch_height=True)
    assert env.observe()["tip_height"].shape == (1,)
    learner = make_learner("chime", env, seed=0)
    assert "tip_height" in learner.observer.context_only
    assert "tip_height" not in saht.make("yumi-table").observe()
    state = learner.observer(env)  # a world with its own context-only observable and no heading
    assert "heading" not in state and state["tip_height"].shape == (1,)
    for _ in range(30):
        learner.step()
    assert learner.failed_episodes == 0
