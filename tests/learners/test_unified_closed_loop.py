"""The unified ``saht``'s closed loop (issue 35): recall as the planner's first proposal with
repair, plan-or-recall by predicted success, one learning progress for every module, the
teachers' demonstrations for H, and planning work measured; every switch tested."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import saht
from saht.core.errors import ConfigError
from saht.learners import make_learner
from saht.learners.chime import ModelSelection
from saht.learners.planning.recall import predicted_distance
from saht.learners.progress import LearningProgress, goal_in_map
from saht.learners.unified_options import PLANNING_COLUMNS
from saht.learners.unified_social import absorb_demonstrations


@pytest.fixture(scope="module")
def trained():
    """500 playground episodes of the default ``saht``: H controls the robot."""
    learner = make_learner("saht", saht.make("playground"), seed=1).learn(500)
    assert learner.hierarchy.controllers("robot")
    return learner


def _attempt_tools(learner, slip_at: int | None):
    """A fresh playground at its reset state and an evaluation executor over it whose
    primitive number ``slip_at`` (from 1) is executed reversed (a perturbation)."""
    env = saht.make("playground")
    env.reset(seed=0)
    env.begin_episode()
    observer = learner.observer
    count = [0]

    def act(primitive):
        count[0] += 1
        env.execute(-primitive if count[0] == slip_at else primitive)
        return observer.normalise(observer(env))

    state = observer.normalise(observer(env))
    executor = learner.planning.executor(act, state, {}, np.random.default_rng(0), 30, 0.0, learning=False)
    return executor


def _robot_policy_and_goal(learner):
    """Three primitives that move the robot, and where they bring it from the reset state."""
    policy = np.array([[0.6, 0.6], [0.6, 0.6], [0.5, -0.4]])
    executor = _attempt_tools(learner, None)
    for primitive in policy:
        executor.run_primitive(primitive)
    return policy, executor.state["robot"].copy()


def test_forward_models_predict_a_recalled_policy_from_the_current_context(trained):
    policy, goal = _robot_policy_and_goal(trained)
    state = _attempt_tools(trained, None).state
    primitives = trained.env.policy_space.normalize(policy)
    near = predicted_distance(trained.hierarchy, state, primitives, "robot", goal)
    far = predicted_distance(trained.hierarchy, state, -primitives, "robot", goal)
    assert near < 0.06 < far
    assert predicted_distance(trained.hierarchy, state, primitives[:0], "robot", goal) == float("inf")


@pytest.mark.parametrize("repair", [True, False])
def test_repair_recovers_a_perturbed_recalled_execution(trained, monkeypatch, repair):
    learner = trained
    policy, goal_n = _robot_policy_and_goal(learner)
    goal = learner.observer.spaces["robot"].denormalize(goal_n)
    monkeypatch.setattr(
        learner, "unified", dataclasses.replace(learner.unified, recall="always", repair=repair)
    )
    monkeypatch.setattr(learner, "recall_policy", lambda *args: policy)
    executor = _attempt_tools(learner, slip_at=2)  # the second primitive slips
    recalled, replanned = learner.reach_goal(executor, "robot", goal)
    miss = float(np.linalg.norm(executor.state["robot"] - goal_n))
    if repair:  # the slip is seen at once: the rest is dropped and the planner takes over
        assert recalled == 2 and replanned and miss < 0.05
    else:  # open loop to the end: the slip's error stays
        assert recalled == 3 and not replanned and miss > 0.1


def test_plan_or_recall_by_predicted_success(trained, monkeypatch):
    learner = trained
    policy, goal_n = _robot_policy_and_goal(learner)
    goal = learner.observer.spaces["robot"].denormalize(goal_n)
    unified = dataclasses.replace(learner.unified, recall="predicted", repair_tolerance=0.1)
    monkeypatch.setattr(learner, "unified", unified)
    monkeypatch.setattr(learner, "recall_policy", lambda *args: policy)
    executor = _attempt_tools(learner, None)
    assert learner.reach_goal(executor, "robot", goal)[0] == 3  # predicted to reach: recalled
    monkeypatch.setattr(learner, "recall_policy", lambda *args: -policy)
    monkeypatch.setattr(learner, "_planned_miss", lambda subspace: 0.0)  # a planner that delivers
    executor = _attempt_tools(learner, None)
    assert learner.reach_goal(executor, "robot", goal)[0] == 0  # predicted to miss: planned
    assert np.linalg.norm(executor.state["robot"] - goal_n) < 0.05
    monkeypatch.setattr(learner, "_planned_miss", lambda subspace: 1.0)  # a planner that misses
    executor = _attempt_tools(learner, None)
    assert learner.reach_goal(executor, "robot", goal)[0] == 3  # its record says: recall instead
    monkeypatch.setattr(learner, "unified", dataclasses.replace(learner.unified, recall="off"))
    monkeypatch.setattr(learner, "recall_policy", lambda *args: policy)
    executor = _attempt_tools(learner, None)
    assert learner.reach_goal(executor, "robot", goal)[0] == 0  # recall switched off


def test_learning_progress_prefers_a_learnable_module_over_a_distractor():
    progress = LearningProgress(window=40, epsilon=0.2)
    rng, noise = np.random.default_rng(3), np.random.default_rng(4)
    pairs = [("space:learnable", "autonomous"), ("space:distractor", "autonomous")]
    chosen = {"space:learnable": 0, "space:distractor": 0}
    for _ in range(200):
        module, strategy = progress.choose(pairs, {"autonomous": 1.0}, rng)
        chosen[module] += 1
        if module == "space:learnable":  # competence rises as it is practised
            competence = min(1.0, chosen[module] / 150) + 0.05 * noise.random()
        else:  # nothing to learn: the competence is noise
            competence = 0.2 * noise.random()
        progress.record(module, strategy, competence)
    assert chosen["space:learnable"] > 2 * chosen["space:distractor"]
    assert progress.progress("space:learnable", "autonomous") > progress.progress(
        "space:distractor", "autonomous"
    )
    restored = LearningProgress(40, 0.2)
    restored.load_state(progress.state())
    assert restored.progress("space:learnable", "autonomous") == progress.progress(
        "space:learnable", "autonomous"
    )


def test_module_choice_switch_and_the_common_competence_scale(trained):
    assert trained.progress.state()["keys"]  # the default learns one progress per module
    modules = trained.goals.modules()
    assert ("space:robot", "autonomous") in modules and ("space:robot", "planning") not in modules
    assert any(m.startswith("model:") and s == "planning" for m, s in modules)
    space = trained.env.outcome_spaces["robot"]
    goal_n = np.array([0.5, 0.5])
    selection = ModelSelection("robot", "planning", space.denormalize(goal_n), goal_n, 1, model=0)
    reached = {"robot": space.denormalize(np.array([0.55, 0.5]))}
    one, twelve = (trained.competence(selection, reached, n) for n in (1, 12))
    assert one == twelve == pytest.approx(1 - 0.05 / np.sqrt(2))  # γ-free: length does not count
    interest = make_learner("saht", saht.make("playground"), seed=1, params={"module_choice": "interest"})
    assert interest.competence(selection, reached, 12) < interest.competence(selection, reached, 1)
    interest.learn(60)
    assert not interest.progress.state()["keys"]
    selection = goal_in_map(trained.goals.subspace_map, "object1", "autonomous", np.random.default_rng(0))
    assert selection.subspace == "object1" and 0 <= selection.goal_normalized.min() <= 1


def _teacher_step(learner, strategy, subspace):
    space = learner.env.outcome_spaces[subspace]
    goal_n = np.full(space.dim, 0.5)
    selection = ModelSelection(subspace, strategy, space.denormalize(goal_n), goal_n, 2, model=-1)
    learner.goals.select = lambda rng: selection
    learner.step()


@pytest.mark.parametrize("on", [True, False])
def test_teachers_demonstrations_enter_the_hierarchy(on):
    learner = make_learner("saht", saht.make("playground"), seed=0, params={"teacher_transitions": on})
    _teacher_step(learner, "policy-teacher", "robot")
    demonstrated = sum(
        len(np.atleast_2d(d)) for d, _ in learner.strategies["policy-teacher"].demonstrations("robot")[0]
    )
    extra = len(learner.transitions.episode) - learner.primitives
    assert extra == (demonstrated if on else 0)
    _teacher_step(learner, "procedural-teacher", "object1")
    assert (("object1", "robot") in learner.hierarchy.suggested) == on


def test_suggested_pairs_are_tested_before_their_feature_is_controllable(trained):
    learner = make_learner("saht", saht.make("playground"), seed=0).learn(40)
    hierarchy = learner.hierarchy
    absorb_demonstrations(learner, learner.strategies["procedural-teacher"], "object1")
    assert ("object1", "robot") in hierarchy.suggested
    hierarchy.suggested.add(("reward", "object1"))  # as a reward demonstration would say
    assert not hierarchy.controllable("object1")
    log = learner.transitions
    log.changed["reward"].data[-1] = True  # as if the reward had just changed, with data enough
    usable = log.usable
    log.usable = lambda space, *a: np.ones(len(log.episode), bool) if space == "reward" else usable(space, *a)
    assert ("reward", "object1") in hierarchy._candidates(0, np.random.default_rng(0))
    hierarchy.suggested.clear()
    hierarchy._tested.clear()
    assert ("reward", "object1") not in hierarchy._candidates(0, np.random.default_rng(0))


def test_planning_work_is_recorded_and_written(trained, tmp_path):
    work = trained.work
    assert len(work) and len(work) == int(
        np.sum(trained.log.strategy.data == trained.log.strategies.index("planning"))
    )
    rows = np.array(work.rows())
    assert (rows[:, 2] >= 0).all() and rows[:, 3].sum() > 0 and rows[:, 1].sum() > 0
    trained.write_outputs(tmp_path)
    lines = (tmp_path / "planning.csv").read_text().splitlines()
    assert lines[0] == ",".join(PLANNING_COLUMNS) and len(lines) == len(work) + 1
    fifths = trained.summary_extra()["planning_milliseconds_by_fifth"]
    assert len(fifths) == 5 and any(v is not None and v > 0 for v in fifths)


def test_bad_switches_are_refused():
    env = saht.make("playground")
    with pytest.raises(ConfigError, match="recall"):
        make_learner("saht", env, params={"recall": "sometimes"})
    with pytest.raises(ConfigError, match="module_choice"):
        make_learner("saht", env, params={"module_choice": "luck"})
    with pytest.raises(ConfigError, match="macro_actions"):
        make_learner("saht", env, params={"macro_actions": "sometimes"})
    with pytest.raises(ConfigError, match="eval_choice"):
        make_learner("saht", env, params={"eval_choice": "guess"})


def test_macro_actions_shorten_plans_and_count_their_primitives(trained):
    learner = trained
    record = learner.hierarchy.controllers("robot")[0]
    executor = _attempt_tools(learner, None)
    start = executor.state["robot"]
    goal = np.clip(start + np.array([0.25, 0.1]), 0, 1)
    found = learner.macros.plan(record, executor.state, goal, budget=12)
    assert found is not None and len(found.primitives) <= 12
    assert np.linalg.norm(found.waypoints[-1] - goal) <= learner.chime.execution.goal_tolerance
    steps = learner.planner.plan(record.model, start, goal, np.random.default_rng(0))
    assert steps.success and len(found.waypoints) - 1 < len(steps)  # fewer edges: skills, not steps
    tight = learner.macros.plan(record, executor.state, goal, budget=2)
    assert tight is None or len(tight.primitives) <= 2  # K counts the macros' primitives
    executor.reach("robot", goal, record)  # closed loop: the chain first, then repaired
    assert executor.plans[0].macros >= 1
    chain = executor.trace[0]  # drawn from where the robot stood, through the macros' ends
    assert chain.first == 0 and np.array_equal(chain.waypoints[0], start)
    assert np.array_equal(chain.waypoints, executor.plans[0].waypoints)
    assert np.linalg.norm(executor.state["robot"] - goal) < 0.05


def test_macro_chains_keep_off_the_learned_obstacles(trained):
    """A stored sequence replayed elsewhere knows nothing of the walls there: a macro whose path,
    moved to the node, runs into a learned obstacle point is no edge (a chain planned across the
    inner wall ran the robot into it)."""
    from saht.learners.planning import ObstacleMap

    learner = trained
    record = learner.hierarchy.controllers("robot")[0]
    state = _attempt_tools(learner, None).state
    start = state["robot"]
    goal = np.clip(start + np.array([0.25, 0.1]), 0, 1)
    free = learner.macros.plan(record, state, goal, budget=12)
    assert free is not None
    wall = ObstacleMap(learner.chime.planner.obstacle_radius)
    for t in np.linspace(0.2, 0.8, 7):  # a wall across the free chain's first edge
        middle = start + t * (free.waypoints[1] - start)
        direction = free.waypoints[1] - start
        across = np.array([-direction[1], direction[0]]) / np.linalg.norm(direction)
        for offset in np.linspace(-0.1, 0.1, 9):
            wall.add(middle + offset * across)
    assert wall.blocked(start, free.waypoints[1])
    found = learner.macros.plan(record, state, goal, budget=12, obstacles=wall)
    assert found is not None and not np.allclose(found.waypoints[1], free.waypoints[1])  # around it
    assert np.linalg.norm(found.waypoints[-1] - goal) <= learner.chime.execution.goal_tolerance
    macros = learner.macros.macros(record)
    position = start
    for end in found.waypoints[1:]:  # each edge is a stored path clear of the wall
        segments = [
            learner.macros._path(macros, m, position)
            for m in range(len(macros))
            if np.allclose(np.clip(position + macros.effect[m], 0, 1), end)
        ]
        assert any(not wall.blocked_many(*s).any() for s in segments)
        position = end


def test_macros_are_continuous_prefixes_of_episodes(trained):
    from saht.learners.planning.macros import _prefixes

    log = trained.transitions
    starts, lengths = _prefixes(log, len(log), 12)
    ends = starts + lengths - 1
    assert (lengths >= 1).all() and (log.episode.data[starts] == log.episode.data[ends]).all()
    robot_before, robot_after = log.before["robot"].data, log.after["robot"].data
    for s, e in zip(starts[lengths > 1][:200], ends[lengths > 1][:200], strict=True):
        assert np.allclose(robot_before[s + 1 : e + 1], robot_after[s:e])


def test_macro_switch_and_planning_csv_column():
    default = make_learner("saht", saht.make("playground"), seed=1)
    assert default.macros.primitive_only
    every = make_learner("saht", saht.make("playground"), seed=1, params={"macro_actions": "all"})
    assert not every.macros.primitive_only
    learner = make_learner("saht", saht.make("playground"), seed=1, params={"macro_actions": "off"})
    assert learner.macros is None
    learner.learn(300)
    assert len(learner.work) and not np.array(learner.work.rows())[:, 6].any()


def test_competence_predictor_per_goal_draws_where_competence_changes():
    progress = LearningProgress(window=40, epsilon=0.0)
    rng = np.random.default_rng(5)
    for t in range(80):  # around v = 0.5 the learner became competent; elsewhere nothing changed
        goal = rng.random()
        learnt = t >= 40 and abs(goal - 0.5) < 0.15
        progress.record("space:reward", "autonomous", 1.0 if learnt else 0.1, np.array([goal]))
    draws = [progress.goal_by_prediction("space:reward", rng) for _ in range(200)]
    near = np.mean([abs(g - 0.5) < 0.2 for g in draws])
    assert near > 0.8  # uniform draws would put 40% there
    assert progress.goal_by_prediction("space:robot", rng) is None  # no one-dimensional history
    restored = LearningProgress(40, 0.0)
    restored.load_state(progress.state())
    assert restored.state() == progress.state()


@pytest.mark.parametrize("on", [True, False])
def test_goal_predictor_switch(on, monkeypatch):
    learner = make_learner("saht", saht.make("playground"), seed=2, params={"goal_predictor": on})
    monkeypatch.setattr(learner.progress, "choose", lambda *args: ("space:reward", "autonomous"))
    monkeypatch.setattr(learner.progress, "goal_by_prediction", lambda *args: 0.123)
    selection = learner.goals.select(np.random.default_rng(0))
    assert selection.subspace == "reward"
    assert (float(selection.goal_normalized[0]) == 0.123) == on
    robot = learner.goals  # a two-dimensional module keeps its map's regions
    monkeypatch.setattr(learner.progress, "choose", lambda *args: ("space:robot", "autonomous"))
    assert float(robot.select(np.random.default_rng(0)).goal_normalized[0]) != 0.123


def test_saht_report_summarises_planning_work(tmp_path):
    from saht.runs import rundir
    from saht.runs.experiment import RunConfig, run_experiment
    from saht.studies.report.planning import planning_fifths, planning_summary, planning_table

    config = RunConfig(
        env="playground", learner="saht", episodes=300, eval_every=300, seed=0, out=str(tmp_path / "run")
    )
    run_experiment(config, progress=False)
    run = rundir.read_finished_run(tmp_path / "run")
    summary = planning_summary([run])
    quantities = dict(zip(summary["quantity"], summary["value"], strict=True))
    assert "nodes per planned goal, first fifth" in quantities
    assert quantities["nodes per planned goal fell (first → last fifth)"] in ("0/1", "1/1")
    lines = planning_table(summary, "playground")
    assert lines[0].startswith("### Planning work") and len(lines) == 4 + len(summary) + 1
    import pandas as pd

    table = pd.read_csv(tmp_path / "run" / "planning.csv")
    fifths = planning_fifths(table, 300)
    assert fifths["planned"].sum() == len(table)
    last = table[table["episode"] >= 240]
    assert len(last) and fifths["nodes"].iloc[4] == pytest.approx(last["nodes"].mean())


def test_batched_macro_path_checks_match_the_one_macro_reference(trained):
    """The planner checks the stored paths of many macros against the learned obstacles in one
    vectorised call; each answer equals the check of that macro's own path, segment by segment."""
    from saht.learners.planning import ObstacleMap

    learner = trained
    record = learner.hierarchy.controllers("robot")[0]
    macros = learner.macros.macros(record)
    rng = np.random.default_rng(3)
    wall = ObstacleMap(learner.chime.planner.obstacle_radius)
    for point in rng.uniform(0.3, 0.7, size=(40, 2)):
        wall.add(point)
    chosen = rng.choice(len(macros), size=min(200, len(macros)), replace=False)
    position = np.array([0.45, 0.55])
    batched = learner.macros._blocked_paths(macros, chosen, position, wall)
    one_by_one = [wall.blocked_many(*learner.macros._path(macros, int(m), position)).any() for m in chosen]
    assert batched.tolist() == one_by_one
    assert 0 < batched.sum() < len(chosen)  # the wall blocks some paths and not others


def test_macro_search_checks_at_most_scan_macros_per_node(trained):
    """Among many blocked macros a node checks at most ``scan`` of them (nearest the goal first)."""
    from saht.learners.planning import ObstacleMap

    learner = trained
    record = learner.hierarchy.controllers("robot")[0]
    macros = learner.macros.macros(record)
    wall = ObstacleMap(learner.chime.planner.obstacle_radius)
    for point in np.random.default_rng(4).uniform(0.0, 1.0, size=(400, 2)):
        wall.add(point)
    found = np.arange(len(macros))
    order = np.arange(len(macros))
    position = np.array([0.5, 0.5])
    learner.macros.scan = len(macros)
    every = learner.macros._free(macros, found, position, order, wall)
    learner.macros.scan = 40
    few = learner.macros._free(macros, found, position, order, wall)
    assert all(j < 40 for j in few) and few == [j for j in every if j < 40][: len(few)]
