"""saht render: a GIF for each built-in environment, one frame for the reset state and one per
primitive, of the figure's size."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import saht
from saht.errors import ConfigError
from saht.experiment import RunConfig, run_experiment
from saht.render import record, render

CASES = {  # environment: (learner, episodes, test set, figure size in inches)
    "simple-arm": ("sagg-riac", 40, "hand", (4, 4)),
    "playground": ("chime", 20, "robot", (4, 4)),
    "yumi-table": ("sgim-pb", 16, "touch", (8, 4)),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for env, (learner, episodes, _, _) in CASES.items():
        config = RunConfig(env=env, learner=learner, episodes=episodes, eval_every=episodes, seed=1)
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
    if env != "playground":  # open loop: one frame per primitive of the best policy
        assert len(frames) == 1 + len(run.learner.policy_for(subspace, goal))
    path = render(run, subspace, goal, tmp_path / "sub" / f"{env}.gif", fps=4, dpi=40)
    with Image.open(path) as image:
        assert image.format == "GIF"
        assert image.n_frames == len(frames)
        assert image.size == (width * 40, height * 40)
        assert image.info["duration"] == 250


def test_render_refuses_bad_input_in_one_line(runs, tmp_path):
    run = runs["simple-arm"]
    with pytest.raises(ConfigError, match="fps must be a positive number"):
        render(run, "hand", [0.1, 0.2], tmp_path / "a.gif", fps=0)
    with pytest.raises(ConfigError, match="unknown outcome subspace 'lamp'"):
        render(run, "lamp", [0.1], tmp_path / "a.gif")
    assert not (tmp_path / "a.gif").exists()
