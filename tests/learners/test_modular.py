"""The modular goal-exploration learners: amb, rmb, frgb, sgs, fc."""

import numpy as np
import pytest

import saht
from saht.core.errors import ConfigError
from saht.envs.base import Environment
from saht.core.spaces import Box
from saht.learners import make_learner, registered_learners
from saht.learners.base import Callback
from saht.learners.evaluation import Evaluator
from saht.learners.modular import ModuleProgress, curriculum_modules
from saht.runs.checkpoint import latest_checkpoint, load_checkpoint, save_checkpoint

MODULAR = ("amb", "rmb", "frgb", "sgs", "fc")
DISTRACTORS = ("distractor1", "distractor2", "static1", "static2")


def arm_tools():
    return saht.make("arm-tools", test_pool=20000, n_test_goals=20)


def test_the_modular_learners_are_listed():
    assert set(MODULAR) <= set(registered_learners())


@pytest.mark.parametrize("name", MODULAR)
def test_error_falls_on_the_small_arm(name):
    """After the random bootstrap, goal exploration brings the error down on the 3-joint arm."""
    env = saht.make("simple-arm", "low_dimensional")
    goals = {"hand": env.test_goals()["hand"][:30]}
    learner = make_learner(name, env, seed=0, params={"bootstrap": 10})
    evaluate = Evaluator(saht.make("simple-arm", "low_dimensional"), goals, seed=1).evaluate
    learner.learn(10)
    before = evaluate(learner)[0].mean_error
    learner.learn(600)
    after = evaluate(learner)[0].mean_error
    assert after < 0.7 * before, (before, after)


def _share(learner, names):
    subspaces = learner.log.goal_subspace.data
    ids = [learner.env.subspace_names.index(n) for n in names]
    with_goal = subspaces >= 0
    return np.isin(subspaces, ids).sum() / with_goal.sum()


def test_amb_avoids_the_distractor_modules_that_rmb_chooses():
    shares = {}
    for name in ("amb", "rmb"):
        learner = make_learner(name, arm_tools(), seed=0)
        learner.learn(1500)
        shares[name] = _share(learner, DISTRACTORS)
    assert shares["rmb"] == pytest.approx(4 / 9, abs=0.05)
    assert shares["amb"] < 0.6 * shares["rmb"], shares


def test_a_static_outcome_has_no_progress_and_a_learnt_one_has():
    static = ModuleProgress(2, window=5)
    moving = ModuleProgress(2, window=5)
    rng = np.random.default_rng(0)
    for _ in range(30):
        goal = rng.random(2)
        static.add(goal, np.array([0.3, 0.3]))
        moving.add(goal, goal + 0.01 * rng.standard_normal(2) if len(moving) > 10 else rng.random(2))
    assert static.interest == 0.0
    assert moving.interest > 0.01


def test_fc_follows_the_dependencies_in_equal_shares():
    env = arm_tools()
    assert curriculum_modules(env) == ["hand", "stick1", "stick2", "object1", "object2"]
    learner = make_learner("fc", env, seed=0, params={"bootstrap": 0, "motor_babbling": 0.0})
    learner.learn(500)
    chosen = [env.subspace_names[i] for i in learner.log.goal_subspace.data]
    assert chosen == [m for m in curriculum_modules(env) for _ in range(100)]


class _Undeclared(Environment):
    """A world that declares no dependencies."""

    def __init__(self):
        self.policy_space = Box("motor", [-1.0], [1.0])
        self.outcome_spaces = {"x": Box("x", [-1.0], [1.0])}

    def reset(self, seed=None):
        pass

    def execute(self, primitive):
        return {"x": np.asarray(primitive, dtype=float)}

    def test_goals(self):
        return {"x": np.zeros((1, 1))}


def test_fc_is_refused_in_one_line_without_dependencies_and_sgs_names_its_space():
    with pytest.raises(
        ConfigError, match=r"needs an environment with dependencies: _Undeclared lacks dependencies"
    ) as err:
        make_learner("fc", _Undeclared())
    assert "\n" not in str(err.value)
    assert make_learner("sgs", arm_tools()).goals.modules == ["object2"]
    assert make_learner("sgs", arm_tools(), params={"goal_space": "stick1"}).goals.modules == ["stick1"]
    with pytest.raises(ConfigError, match="goal_space='nope' is not a subspace"):
        make_learner("sgs", arm_tools(), params={"goal_space": "nope"})
    for name in ("amb", "frgb"):
        with pytest.raises(ConfigError, match="goal_space is sgs's"):
            make_learner(name, arm_tools(), params={"goal_space": "stick1"})
    with pytest.raises(ConfigError, match="random_module"):
        make_learner("amb", arm_tools(), params={"random_module": 1.5})


class _Killed(Exception):
    pass


class _KillAt(Callback):
    """Save a checkpoint at ``episode``, then stop the run as a kill would."""

    def __init__(self, episode, directory):
        super().__init__()
        self.at, self.directory = episode, directory

    def _on_episode(self, learner):
        if learner.episode == self.at:
            save_checkpoint(self.directory, learner.episode, learner.state())
            raise _Killed


@pytest.mark.parametrize("name", MODULAR)
def test_a_checkpoint_resumes_bit_identically(name, tmp_path):
    straight = make_learner(name, arm_tools(), seed=3)
    straight.learn(400)
    first = make_learner(name, arm_tools(), seed=3)
    with pytest.raises(_Killed):  # stopped at episode 250 of a 400-episode run (fc's shares)
        first.learn(400, [_KillAt(250, tmp_path)])
    _, state = load_checkpoint(latest_checkpoint(tmp_path))
    resumed = make_learner(name, arm_tools(), seed=3)
    resumed.load_state(state)
    resumed.learn(400)
    for column in ("goal_subspace", "strategy", "competence", "mode"):
        assert np.array_equal(
            getattr(straight.log, column).data, getattr(resumed.log, column).data, equal_nan=True
        )
    for subspace, rows in straight.log.outcome.items():
        assert np.array_equal(rows.data, resumed.log.outcome[subspace].data, equal_nan=True), subspace


def test_fc_killed_in_a_checkpoint_resumes_bit_identically_from_the_cli(tmp_path):
    """SIGKILL inside the write of a checkpoint, then ``saht resume``: the same files as a run
    never interrupted (fc's curriculum depends on the whole run's budget)."""
    import os
    import signal
    import subprocess
    import sys

    run = [sys.executable, "-m", "saht.cli", "run", "--env", "arm-tools", "--learner", "fc"]
    run += ["--env-param", "test_pool=20000", "--env-param", "n_test_goals=10", "--primitives", "300"]
    run += ["--eval-every-primitives", "100", "--no-progress", "--checkpoint-every", "100"]
    assert subprocess.run([*run, "--out", str(tmp_path / "ref")], capture_output=True).returncode == 0
    killed = subprocess.run(
        [*run, "--out", str(tmp_path / "killed")],
        env={**os.environ, "SAHT_FAULT_KILL_IN_CHECKPOINT": "200"},
        capture_output=True,
    )
    assert killed.returncode == -signal.SIGKILL
    resume = [sys.executable, "-m", "saht.cli", "resume", str(tmp_path / "killed"), "--no-progress"]
    assert subprocess.run(resume, capture_output=True).returncode == 0
    for name in ("evaluation.csv", "episodes.csv"):
        assert (tmp_path / "killed" / name).read_bytes() == (tmp_path / "ref" / name).read_bytes(), name


# -- the learner parameter ``context`` -----------------------------------------------------------
def _digest(learner, results) -> str:
    import hashlib

    h = hashlib.sha256()

    def feed(value):
        if isinstance(value, dict):
            for key in sorted(value):
                h.update(str(key).encode())
                feed(value[key])
        elif isinstance(value, (list, tuple)):
            for item in value:
                feed(item)
        elif isinstance(value, np.ndarray):
            h.update(value.tobytes())
            h.update(str(value.dtype).encode())
        else:
            h.update(repr(value).encode())

    feed(learner.memory.state())
    feed(learner.log.state())
    feed([(r.test_set, r.mean_error) for r in results])
    return h.hexdigest()


#: Memory, log and evaluation of 60 episodes (seed 3) as the modular learners gave them before
#: they had a ``context`` parameter (commit c6f65aa): ``context="none"`` must give the same bits.
BEFORE_CONTEXT = {
    ("playground", "amb"): "24e6c05c968ddb3b368e8e918677fceabbe25bc844b835e0f3438c6eb610b148",
    ("playground", "rmb"): "082940ee38911215d9518a7726c9345682f3df5f1d8170fc67a688ee2e975792",
    ("playground", "frgb"): "3de0351b4c553a54cd7b5295c519118240565c358fc10dd5092a8a3027c02c81",
    ("playground", "sgs"): "da59c3bcdc490c3cba476b4eb4cadc592523a5b108db07626207324388c45fdf",
    ("playground", "fc"): "a6e3787efa63748f8875aa4ed8a8dfb25452a3e5e7dcb2e8c2064eb3c3a27e04",
    ("arm-tools", "amb"): "b20f3099ccb821c08e3f70679e9fbf802602268bae2270d8e460c0b221bcf452",
    ("arm-tools", "frgb"): "49169b325a1acdf4aab105f96da59c96aa0b83894eb89d1d61eb9607eaf2eb8e",
}


@pytest.mark.parametrize("env_name, name", sorted(BEFORE_CONTEXT))
def test_context_none_gives_the_results_of_before(env_name, name):
    kwargs = {"test_pool": 20000, "n_test_goals": 20} if env_name == "arm-tools" else {}
    params = {"bootstrap": 20, "context": "none"}
    if env_name == "playground":
        params["max_policy_length"] = 3
    env = saht.make(env_name, **kwargs)
    learner = make_learner(name, env, seed=3, params=params)
    learner.learn(60)
    results = Evaluator(saht.make(env_name, **kwargs), env.test_goals(), seed=5, budget=4).evaluate(learner)
    assert _digest(learner, results) == BEFORE_CONTEXT[env_name, name]


def _robot_error(name, context, seed=0):
    """The playground's robot error (30 test goals) after 10 and after 1000 episodes."""
    env = saht.make("playground")
    goals = {"robot": env.test_goals()["robot"][:30]}
    params = {"bootstrap": 10, "context": context, **({"goal_space": "robot"} if name == "sgs" else {})}
    learner = make_learner(name, env, seed=seed, params=params)
    evaluate = Evaluator(saht.make("playground"), goals, seed=1).evaluate
    learner.learn(10)
    before = evaluate(learner)[0].mean_error
    learner.learn(1000)
    return learner, before, evaluate(learner)[0].mean_error


@pytest.mark.parametrize("name", MODULAR)
def test_with_context_the_robot_error_falls_where_without_it_does_not(name):
    """On the playground nine episodes in ten start where the last left the robot: with
    ``context=start`` each inverse model recalls from where the robot stands, stores each
    episode's start context, and the error falls; without context it does not fall as far."""
    learner, before, after = _robot_error(name, "start")
    memory = learner.memory
    assert learner.contextual and len(memory.contexts.start) == 1000
    reset = saht.make("playground").context()
    at_reset = [np.array_equal(start, reset) for start in memory.contexts.start.data]
    assert all(at_reset[::10]) and not all(at_reset)
    assert after < 0.9 * before, (before, after)
    _, _, without = _robot_error(name, "none")
    assert after < without, (after, without)


@pytest.mark.parametrize("name", ("amb", "frgb"))
def test_a_contextual_checkpoint_resumes_bit_identically(name):
    params = {"bootstrap": 10, "context": "start", "max_policy_length": 2}
    straight = make_learner(name, saht.make("playground"), seed=2, params=params).learn(45)
    first = make_learner(name, saht.make("playground"), seed=2, params=params).learn(20)  # at a reset
    resumed = make_learner(name, saht.make("playground"), seed=2, params=params)
    resumed.load_state(first.state())
    resumed.learn(45)
    assert _digest(straight, []) == _digest(resumed, [])


def test_context_start_needs_a_world_with_a_context():
    with pytest.raises(ConfigError, match="declares none"):
        make_learner("amb", arm_tools(), params={"context": "start"})
    with pytest.raises(ConfigError, match="declares none"):
        make_learner("frgb", saht.make("simple-arm"), params={"context": "start"})


@pytest.mark.parametrize("name", ("amb", "frgb"))
def test_context_relative_looks_positions_up_in_the_start_frame(name):
    """With ``context=relative`` the modules' inverse models (the memory's) and frgb's flat one
    take the playground's positions in the robot's start frame: the same displacement from two
    starts has the same flat coordinates; the learners run and store contexts."""
    params = {"bootstrap": 10, "context": "relative", "max_policy_length": 2}
    learner = make_learner(name, saht.make("playground"), seed=1, params=params).learn(40)
    assert learner.contextual and len(learner.memory.contexts.start) == 40
    assert learner.memory.relative_subspaces == ("robot", "object1", "object2")
    if name == "frgb":
        env = learner.env
        start = saht.make("playground").context()
        moved = start.copy()
        moved[:2] += 0.1  # the robot stood 0.1, 0.1 away, same heading
        outcome = {"robot": start[:2] + [0.2, -0.1]}
        learner.start_context = start
        here = learner.flatten(outcome)
        learner.start_context = moved
        there = learner.flatten({"robot": moved[:2] + [0.2, -0.1]})
        robot = slice(0, env.outcome_spaces["robot"].dim)
        assert np.allclose(here[robot], there[robot])
        assert not np.allclose(here[robot], env.outcome_spaces["robot"].normalize(outcome["robot"]))
