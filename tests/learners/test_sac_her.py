"""sac-her, the goal-conditioned RL baseline (SB3 SAC + HER): learning, refusals, the extra."""

import builtins
import csv
import json

import numpy as np
import pytest

import saht
from saht.cli import main
from saht.learners import registered_learners
from saht.learners.sac_her import GoalLayout

ARM = ["--env", "simple-arm", "--env-config", "low_dimensional", "--no-progress"]


def _errors(run_dir):
    with open(run_dir / "evaluation.csv") as f:
        return [float(row["mean_error"]) for row in csv.DictReader(f)]


def test_sac_her_is_listed_with_or_without_the_extra():
    assert "sac-her" in registered_learners()


def test_the_reward_is_zero_within_the_tolerance_in_the_goal_subspace_only():
    env = saht.make("playground")
    layout = GoalLayout(env, observed=True)
    names = layout.names
    space = env.outcome_spaces[names[0]]
    target = space.denormalize(np.full(space.dim, 0.5))
    near = space.denormalize(np.full(space.dim, 0.52))
    far = space.denormalize(np.full(space.dim, 0.7))
    desired = layout.goal(names[0], target)
    assert layout.rewards(layout.goal(names[0], near), desired, 0.05)[0] == 0.0
    assert layout.rewards(layout.goal(names[0], far), desired, 0.05)[0] == -1.0
    assert layout.rewards(layout.goal(names[0], None), desired, 0.05)[0] == -1.0
    other = env.outcome_spaces[names[1]]
    same_numbers = layout.goal(names[1], other.denormalize(np.full(other.dim, 0.5)))
    assert layout.rewards(same_numbers, desired, 0.05)[0] == -1.0


def test_without_the_extra_sac_her_is_refused_in_one_line(tmp_path, monkeypatch, capsys):
    real_import = builtins.__import__

    def no_sb3(name, *args, **kwargs):
        if name.split(".")[0] == "stable_baselines3":
            raise ImportError(f"No module named {name!r}", name=name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_sb3)
    assert main(["learners"]) == 0 and "sac-her" in capsys.readouterr().out
    out = tmp_path / "run"
    assert main(["run", "--learner", "sac-her", *ARM, "--episodes", "5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'pip install "saht[rl]"' in err, err
    assert not (out / "summary.json").exists()


def test_checkpoints_are_refused_in_one_line(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    argv = ["run", "--learner", "sac-her", *ARM, "--episodes", "20", "--checkpoint-every", "10"]
    assert main([*argv, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sac-her' cannot checkpoint" in err, err


def test_error_falls_on_the_small_arm(tmp_path):
    """SAC with HER on the 3-joint arm, 300 one-primitive episodes: the error falls below its
    error before learning."""
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    argv = ["run", "--learner", "sac-her", *ARM, "--episodes", "300", "--eval-every", "300"]
    assert main([*argv, "--learner-param", "learning_starts=50", "--out", str(out)]) == 0
    errors = _errors(out)
    assert len(errors) == 2 and errors[-1] < 0.95 * errors[0], errors
    summary = json.loads((out / "summary.json").read_text())
    assert summary["primitives"] == 300


def test_same_seed_same_files(tmp_path):
    pytest.importorskip("stable_baselines3")
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        argv = ["run", "--learner", "sac-her", *ARM, "--episodes", "120", "--eval-every", "60"]
        assert main([*argv, "--learner-param", "learning_starts=40", "--out", str(out)]) == 0
        runs.append(out)
    for name in ("evaluation.csv", "episodes.csv", "test_goals.npz"):
        assert (runs[0] / name).read_bytes() == (runs[1] / name).read_bytes(), name


def test_a_run_leaves_nothing_in_the_temporary_directory(tmp_path, monkeypatch):
    """SB3's default logger made a directory /tmp/SB3-<time> per run; the learner's writes none
    (the run directory holds everything the run writes)."""
    pytest.importorskip("stable_baselines3")
    import tempfile

    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    out = tmp_path / "run"
    argv = ["run", "--learner", "sac-her", *ARM, "--episodes", "30", "--eval-every", "30"]
    assert main([*argv, "--learner-param", "learning_starts=10", "--out", str(out)]) == 0
    assert list(temporary.iterdir()) == []
    assert (out / "evaluation.csv").exists()
