"""saht render: a GIF for each built-in environment, one frame for the reset state and one per
primitive, of the figure's size; on the playground, the waypoints of the closed-loop learners' plans
(the chain of subgoals the planner chose through the hierarchy H), and none for open-loop ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

import saht
from saht.core.errors import ConfigError
from saht.runs.experiment import RunConfig, run_experiment
from saht.learners import make_learner
from saht.studies.render import _draw_playground, record, render

CASES = {  # environment: (learner, episodes, test set, figure size in inches); seed 0
    "simple-arm": ("sagg-riac", 40, "hand", (4, 4)),
    "playground": ("chime", 300, "robot", (4, 4)),  # H holds robot→wheels and object1→robot
    "yumi-table": ("sgim-pb", 16, "touch", (8, 4)),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for env, (learner, episodes, _, _) in CASES.items():
        config = RunConfig(env=env, learner=learner, episodes=episodes, eval_every=episodes, seed=0)
        config.out = str(root / env)
        run_experiment(config, progress=False)
        out[env] = saht.load(root / env)
    return out


@pytest.mark.parametrize("env", list(CASES))
def test_render_writes_a_gif_with_a_frame_per_primitive(env, runs, tmp_path):
    run = runs[env]
    _, _, test_set, (width, height) = CASES[env]
    subspace = run.subspace(test_set)
    goal = run.test_goals[test_set][0]
    fresh = type(run.env)(**run.env.get_config())
    frames, reached = record(run.learner, fresh, subspace, goal, seed=0)
    assert len(frames) >= 2 and [f.index for f in frames] == list(range(len(frames)))
    assert np.array_equal(reached, run.learner.reach(subspace, goal, seed=0))
    if env != "playground":  # open loop: one frame per primitive of the best policy, no plan
        assert len(frames) == 1 + len(run.learner.policy_for(subspace, goal))
        assert not any(f.plan for f in frames)
    path = render(run, subspace, goal, tmp_path / "sub" / f"{env}.gif", fps=4, dpi=40)
    with Image.open(path) as image:
        assert image.format == "GIF"
        assert image.n_frames == len(frames)
        assert image.size == (width * 40, height * 40)
        assert image.info["duration"] == 250


def test_render_refuses_bad_input_in_one_line(runs, tmp_path):
    run = runs["simple-arm"]
    with pytest.raises(ConfigError, match="fps must be a number from"):
        render(run, "hand", [0.1, 0.2], tmp_path / "a.gif", fps=0)
    with pytest.raises(ConfigError, match="unknown outcome subspace 'lamp'"):
        render(run, "lamp", [0.1], tmp_path / "a.gif")
    assert not (tmp_path / "a.gif").exists()


def _inside_arena(points) -> bool:
    return bool(np.all(np.abs(np.asarray(points)) <= 1.0))


def _check_plan_frames(frames, subspace: str, goal, tolerance: float = 1e-9) -> None:
    """Every primitive was driven by a plan in ``subspace`` (depth 0) whose waypoints lie in the
    arena and start where the thing planned for was when the plan was made; a plan that reached
    ends at the goal (a chain of macro-actions within ``tolerance``, raw units: its last waypoint
    is where its last stored sequence is expected to end)."""
    start = {"robot": lambda w: w["robot"], "object1": lambda w: w["objects"][0]}
    assert all(f.plan for f in frames)
    for frame in frames:
        assert frame.plan[0].depth == 0 and frame.plan[0].space == subspace
        assert [c.depth for c in frame.plan] == sorted(c.depth for c in frame.plan)
        for chain in frame.plan:
            assert chain.drives(max(frame.index, 1))
            assert chain.waypoints.ndim == 2 and len(chain.waypoints) >= 2
            assert _inside_arena(chain.waypoints)
            where = start[chain.space](frames[chain.first].world)
            assert np.allclose(chain.waypoints[0], where, atol=1e-9)  # raw units, not normalised
    last = frames[-1].plan[0]
    if last.status == "reached":
        assert np.linalg.norm(last.waypoints[-1] - goal) <= tolerance


def test_playground_frames_show_the_plan_waypoints(runs, tmp_path):
    run = runs["playground"]
    learner = run.learner
    goal = run.test_goals["robot-behind-obstacle"][0]
    frames, _ = record(learner, type(run.env)(**run.env.get_config()), "robot", goal, seed=0)
    assert len(frames) >= 3
    _check_plan_frames(frames, "robot", goal)
    assert [c.space for c in learner.last_plan] == ["robot"] * len(learner.last_plan)
    drawn = [sum(len(c.waypoints) - 1 for c in f.plan) for f in frames]

    fig = Figure(figsize=(4, 4), dpi=40)
    ax = fig.subplots()
    _draw_playground([ax], run.env, frames, 0, "robot", goal)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["plan waypoints (robot)", "goal"]
    numbers = [t.get_text() for t in ax.texts]
    assert numbers == [str(k) for k in range(1, drawn[0] + 1)]  # numbered in plan order

    path = render(run, "robot", goal, tmp_path / "plan.gif", fps=4, dpi=40)
    with Image.open(path) as image:
        assert image.n_frames == len(frames)

    # an attempt that plans nothing (no model controls the reward yet) leaves no plan behind
    assert not learner.hierarchy.controllers("reward")
    frames, _ = record(learner, type(run.env)(**run.env.get_config()), "reward", [0.5], seed=0)
    assert learner.last_plan == [] and not any(f.plan for f in frames)


def test_the_plan_goes_down_the_hierarchy_to_the_robot(runs):
    """Pushing object1: its waypoints, and the robot positions behind it set first (depth 1)."""
    run = runs["playground"]
    learner = run.learner
    assert learner.hierarchy.controllers("object1")
    goal = run.test_goals["object1"][0]
    frames, _ = record(learner, type(run.env)(**run.env.get_config()), "object1", goal, seed=0)
    _check_plan_frames(frames, "object1", goal)
    assert all([c.space for c in f.plan] == ["object1", "robot"] for f in frames)
    assert {(c.space, c.depth) for c in learner.last_plan} == {("object1", 0), ("robot", 1)}
    robot_subgoals = {tuple(np.round(f.plan[1].waypoints[-1], 6)) for f in frames}
    assert len(robot_subgoals) > 1  # the subgoals change as the plan goes


def test_saht_draws_its_plans_and_none_when_it_recalls(monkeypatch):
    # saht's own planning (macro-actions first, then CHIME's tree): every primitive is driven by
    # a drawn plan; a macro chain ends within the goal tolerance (normalised 0.02: 0.04 in the
    # arena's units), where its last stored sequence is expected to end
    learner = make_learner("saht", saht.make("playground"), seed=1, params={"eval_choice": "plan"})
    learner.learn(300)
    goal = saht.make("playground").test_goals()["robot"][0]
    frames, _ = record(learner, saht.make("playground"), "robot", goal)
    arena = learner.observer.spaces["robot"]
    tolerance = learner.chime.execution.goal_tolerance * float(arena.range[0]) + 1e-9
    _check_plan_frames(frames, "robot", goal, tolerance)
    monkeypatch.setattr(learner, "params", dataclasses.replace(learner.params, eval_choice="recall"))
    frames, _ = record(learner, saht.make("playground"), "robot", goal)
    assert len(frames) >= 2 and learner.last_plan == [] and not any(f.plan for f in frames)


def test_open_loop_learners_record_no_plan():
    learner = make_learner("sagg-riac", saht.make("playground"), seed=0).learn(30)
    goal = saht.make("playground").test_goals()["robot"][0]
    frames, _ = record(learner, saht.make("playground"), "robot", goal)
    assert len(frames) >= 2 and not any(f.plan for f in frames)
    assert getattr(learner, "last_plan", []) == []
