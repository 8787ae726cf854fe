"""The learner parameter ``context``: off, today's results bit for bit; on, every recalling
learner stores start contexts and recalls from the current one; the contract's checker."""

import hashlib

import numpy as np
import pytest

import saht
from saht.core.errors import ConfigError, EnvironmentFailure
from saht.core.spaces import Box
from saht.envs.checker import check_environment
from saht.learners.evaluation import Evaluator
from saht.learners.registry import make_learner


def _digest(value, h) -> None:
    if isinstance(value, dict):
        for key in sorted(value):
            h.update(str(key).encode())
            _digest(value[key], h)
    elif isinstance(value, (list, tuple)):
        for item in value:
            _digest(item, h)
    elif isinstance(value, np.ndarray):
        h.update(value.tobytes())
        h.update(str(value.dtype).encode())
    else:
        h.update(repr(value).encode())


def _learned(env_name, learner_name, episodes, params, seed=3):
    env = saht.make(env_name)
    learner = make_learner(learner_name, env, seed=seed, params=params)
    learner.learn(episodes)
    evaluator = Evaluator(saht.make(env_name), env.test_goals(), seed=5, budget=4)
    return learner, evaluator.evaluate(learner)


#: Memory, log and evaluation of short runs on the three built-in worlds, as the code before the
#: contextual memory gave them (commit 09cb062): ``context="none"`` must give the same bits.
#: Change a hash only with a change of results that is intended and stated.
BEFORE_CONTEXT = [
    ("simple-arm", "sagg-riac", 200, {}, "3cefe535fd65f2401328e598954616eaa50776f6692b6378778c74c531a1a131"),
    ("yumi-table", "im-pb", 40, {}, "0e0a5b7e77f2b8cea8e3643c1e619c448a47968b46e51b8f1e7b7c2b7db71079"),
    (
        "playground",
        "sagg-riac",
        100,
        {"max_policy_length": 4},
        "ce3a2aaa4ff7a62feb10c6692b74f84f34d545c6f0ef18a10dfe34c26ca1e873",
    ),
    ("playground", "chime", 20, {}, "866ee54d84c32bba1a739b0cb89b9916878ceb1d683abe1ac3bac435ec272774"),
]


@pytest.mark.parametrize("env_name, learner_name, episodes, params, expected", BEFORE_CONTEXT)
def test_context_none_gives_the_results_of_before(env_name, learner_name, episodes, params, expected):
    learner, results = _learned(env_name, learner_name, episodes, {**params, "context": "none"})
    h = hashlib.sha256()
    _digest(learner.memory.state(), h)
    _digest(learner.log.state(), h)
    _digest([(r.test_set, r.mean_error) for r in results], h)
    assert h.hexdigest() == expected


def test_context_start_stores_where_each_episode_started():
    env = saht.make("playground")  # reset every 10 episodes: nine in ten start elsewhere
    learner = make_learner("sagg-riac", env, seed=1, params={"context": "start", "max_policy_length": 3})
    learner.learn(30)
    memory = learner.memory
    starts = memory.contexts.start.data
    assert len(starts) == 30
    reset = saht.make("playground").context()
    at_reset = [np.array_equal(start, reset) for start in starts]
    assert all(at_reset[::10]) and not all(at_reset)
    # an episode starts where the last one's last prefix left the world
    for row in range(1, 30):
        if row % 10:
            last_point = int(np.flatnonzero(memory.store.point_policy.data == row - 1)[-1])
            assert np.array_equal(starts[row], memory.point_end_context(last_point))


@pytest.mark.parametrize(
    "env_name, learner_name, episodes",
    [("playground", "random-goal", 20), ("yumi-table", "sgim-pb", 25), ("playground", "saht", 12)],
)
def test_every_recalling_learner_learns_and_is_evaluated_with_context(env_name, learner_name, episodes):
    learner, results = _learned(env_name, learner_name, episodes, {"context": "start"}, seed=0)
    assert learner.contextual and len(learner.memory.contexts.start) == episodes
    assert all(0.0 <= r.mean_error <= 1.0 for r in results)


def test_contextual_chime_and_checkpoints_continue_the_same():
    params = {"context": "start", "max_policy_length": 3}
    whole = make_learner("sagg-riac", saht.make("playground"), seed=2, params=params).learn(24)
    first = make_learner("sagg-riac", saht.make("playground"), seed=2, params=params).learn(10)  # a reset
    resumed = make_learner("sagg-riac", saht.make("playground"), seed=2, params=params)
    resumed.load_state(first.state())
    resumed.learn(24)
    h1, h2 = hashlib.sha256(), hashlib.sha256()
    _digest(whole.memory.state(), h1)
    _digest(resumed.memory.state(), h2)
    assert h1.hexdigest() == h2.hexdigest()
    chime, results = _learned("playground", "chime", 8, {"context": "start"})
    assert chime.memory.contexts.end.data.shape == (chime.memory.n_points, 8)
    assert len(results) == 4


def test_context_needs_a_world_that_declares_one():
    with pytest.raises(ConfigError, match="declares none"):
        make_learner("sagg-riac", saht.make("simple-arm"), params={"context": "start"})
    with pytest.raises(ConfigError, match="context"):
        make_learner("sagg-riac", saht.make("playground"), params={"context": "yes"})


class _BadContext(saht.envs.Environment):
    policy_space = Box("p", [0.0], [1.0])
    context_space = Box("context", [0.0, 0.0], [1.0, 1.0])

    def __init__(self, dims: int = 3) -> None:
        self.dims = dims
        self.outcome_spaces = {"o": Box("o", [0.0], [1.0])}

    def reset(self, seed=None):
        self.x = 0.0

    def execute(self, primitive):
        self.x = float(primitive[0])
        return {"o": np.array([self.x])}

    def test_goals(self):
        return {"o": np.array([[0.5]])}

    def context(self):
        return np.full(self.dims, self.x)


def test_check_environment_checks_a_declared_context():
    with pytest.raises(EnvironmentFailure, match="context\\(\\) must return 2 finite numbers"):
        check_environment(_BadContext(3))
    check_environment(_BadContext(2))
    for name in ("playground", "yumi-table"):
        check_environment(saht.make(name))


def test_the_unified_learner_recalls_from_the_context_it_stands_in(monkeypatch):
    """saht with context=start conditions its recall (first proposal to the planner, at
    training and in evaluation attempts) on the context the world is in when the goal is set."""
    learner = make_learner("saht", saht.make("playground"), 0, {"context": "start"})
    seen = []
    original = learner.memory.best_policy

    def recording(subspace, goal, *args, context=None, **kwargs):
        seen.append((context, learner.context_of(learner.env)))
        return original(subspace, goal, *args, context=context, **kwargs)

    monkeypatch.setattr(learner.memory, "best_policy", recording)
    learner.learn(400)
    assert seen, "saht never recalled a policy"
    assert all(context is not None for context, _ in seen)
    assert any(np.array_equal(context, now) for context, now in seen)


def test_context_relative_looks_the_playground_up_in_the_robots_start_frame():
    params = {"context": "relative", "max_policy_length": 3}
    learner, results = _learned("playground", "sagg-riac", 24, params, seed=1)
    assert learner.memory.relative_subspaces == ("robot", "object1", "object2")
    assert all(0.0 <= r.mean_error <= 1.0 for r in results)
    start = make_learner("sagg-riac", saht.make("playground"), seed=1, params={**params, "context": "start"})
    start.learn(24)
    assert start.memory.relative_subspaces == ()
    goal, context = np.array([0.2, 0.1]), learner.memory.point_start_context(5)
    joint_relative = learner.memory._joint["robot"].joint(goal, context)
    joint_start = start.memory._joint["robot"].joint(goal, context)
    assert not np.array_equal(joint_relative, joint_start)  # the look-up keys differ: the frame is used


def test_context_relative_needs_a_world_that_declares_relative_outcomes():
    with pytest.raises(ConfigError, match="needs a world that declares relative outcomes"):
        make_learner("sagg-riac", saht.make("yumi-table"), params={"context": "relative"})
    with pytest.raises(ConfigError, match="declares none"):
        make_learner("sagg-riac", saht.make("simple-arm"), params={"context": "relative"})


class _BadRelative(_BadContext):
    def __init__(self, broadcast: bool) -> None:
        super().__init__(2)
        self.broadcast = broadcast
        self.relative_outcome_spaces = {"o": Box("o", [-1.0], [1.0])}

    def relative_outcome(self, subspace, outcome, context):
        outcome = np.asarray(outcome, dtype=float)
        if self.broadcast:
            return outcome - np.asarray(context)[..., :1]
        return outcome.reshape(-1)[:1] - 0.5  # a batch loses its rows


def test_check_environment_checks_declared_relative_outcomes():
    check_environment(_BadRelative(broadcast=True))
    with pytest.raises(EnvironmentFailure, match=r"relative_outcome\(.o., \.\.\.\) must return 1 finite"):
        check_environment(_BadRelative(broadcast=False))
