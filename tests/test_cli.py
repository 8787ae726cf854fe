import csv
import json

import pytest

from saht.cli import main


def _run(tmp_path, name, *extra):
    out = tmp_path / name
    argv = [
        "run",
        "--env",
        "simple-arm",
        "--env-config",
        "low_dimensional",
        "--learner",
        "sagg-riac",
        "--episodes",
        "400",
        "--eval-every",
        "100",
        "--out",
        str(out),
        "--no-progress",
        *extra,
    ]
    assert main(argv) == 0
    return out


def test_run_writes_the_run_directory(tmp_path):
    out = _run(tmp_path, "a", "--seed", "1")
    config = json.loads((out / "config.json").read_text())
    assert config["saht_version"] and config["run"]["seed"] == 1
    assert config["resolved"]["env"]["params"]["n_joints"] == 3
    with open(out / "evaluation.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[:3] == ["episode", "subspace", "mean_error"]
    assert [int(r["episode"]) for r in rows] == [0, 100, 200, 300, 400]
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "final_error",
        "mean_final_error",
        "episodes",
        "wall_seconds",
        "episodes_per_second",
        "saht_version",
    ):
        assert key in summary
    assert set(summary["final_error"]) == {"hand"} and summary["episodes"] == 400
    assert (out / "figures" / "evaluation.png").stat().st_size > 1000
    with open(out / "episodes.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:6] == [
        "episode",
        "goal_subspace",
        "strategy",
        "policy_length",
        "procedure",
        "competence",
    ]


def test_same_seed_same_bytes_different_seed_different(tmp_path):
    a = _run(tmp_path, "a", "--seed", "7")
    b = _run(tmp_path, "b", "--seed", "7")
    c = _run(tmp_path, "c", "--seed", "8")
    assert (a / "evaluation.csv").read_bytes() == (b / "evaluation.csv").read_bytes()
    assert (a / "episodes.csv").read_bytes() == (b / "episodes.csv").read_bytes()
    assert (a / "evaluation.csv").read_bytes() != (c / "evaluation.csv").read_bytes()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "--env", "nowhere"], ["unknown environment", "simple-arm"]),
        (["run", "--learner", "nobody"], ["unknown learner", "sagg-riac"]),
        (["run", "--env", "simple-arm", "--env-config", "huge"], ["high_dimensional"]),
        (["run", "--learner-param", "nope=1"], ["nope", "valid"]),
        (["run", "--env", "simple-arm", "--env-param", "n_jionts=3"], ["n_joints"]),
        (["run", "--episodes", "0"], ["episodes"]),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, words, capsys):
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for word in words:
        assert word in err


def test_config_file_unknown_key(tmp_path, capsys):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"episodez": 3}))
    assert main(["run", "--config", str(path)]) == 2
    assert "episodez" in capsys.readouterr().err


def test_lists_and_plot(tmp_path, capsys):
    assert main(["envs"]) == 0 and "simple-arm" in capsys.readouterr().out
    assert main(["learners"]) == 0 and "sagg-riac" in capsys.readouterr().out
    a = _run(tmp_path, "a", "--seed", "1")
    b = _run(tmp_path, "b", "--seed", "2")
    assert main(["plot", str(a), str(b), "--out", str(tmp_path / "fig.png")]) == 0
    assert (tmp_path / "fig.png").stat().st_size > 1000
    assert main(["plot", str(a), str(b), "--out", str(tmp_path / "log.png"), "--log"]) == 0
    assert (tmp_path / "log.png").read_bytes() != (tmp_path / "fig.png").read_bytes()
