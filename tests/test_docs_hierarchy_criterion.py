"""docs/make_hierarchy_criterion.py: per seed, the links of H a claim names (claim 4)."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "make_hierarchy_criterion", ROOT / "docs" / "make_hierarchy_criterion.py"
)
crit = sys.modules["make_hierarchy_criterion"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(crit)

REQUIRE = ["robot<-wheels", "object1,object2<-robot", "reward<-object1,object2"]


def _run(path: Path, seed: int, models: list[tuple[str, str, int | None]]) -> Path:
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps({"run": {"learner": "chime", "seed": seed}}))
    listed = [
        {"outcome_space": o, "input_space": i, "created_episode": 10, "disabled_episode": d}
        for o, i, d in models
    ]
    (path / "models.json").write_text(json.dumps({"format_version": 1, "models": listed}))
    return path


def test_a_run_meets_the_criterion_only_with_every_link_active_at_the_end(tmp_path):
    full = [("robot", "wheels", None), ("object2", "robot", None), ("reward", "object1", None)]
    shortcut = [("robot", "wheels", None), ("object1", "robot", None), ("reward", "robot", None)]
    disabled = [("robot", "wheels", None), ("object1", "robot", None), ("reward", "object2", 900)]
    runs = [
        _run(tmp_path / "a", 2, disabled),
        _run(tmp_path / "b", 0, full),
        _run(tmp_path / "c", 1, shortcut),
    ]
    lines = crit.criterion_table(runs, REQUIRE).split("\n")
    assert lines[2] == "| chime | 0 | yes | yes | yes |"
    assert lines[3] == "| chime | 1 | yes | yes | no |"
    assert lines[4] == "| chime | 2 | yes | yes | no |"
    assert lines[-1] == "chime: every link held at the end in 1 of 3 runs."
    ever = crit.criterion_table(runs, REQUIRE, ever=True).split("\n")
    assert ever[-1] == "chime: every link ever held in 2 of 3 runs."


def test_a_bad_link_or_a_run_without_models_is_named(tmp_path):
    with pytest.raises(SystemExit, match="OUTCOMES<-INPUTS"):
        crit.parse_link("reward->object1")
    with pytest.raises(SystemExit, match="both sides"):
        crit.parse_link("reward<-")
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "config.json").write_text(json.dumps({"run": {"learner": "chime", "seed": 0}}))
    with pytest.raises(SystemExit, match=r"no models\.json"):
        crit.criterion_table([tmp_path / "r"], REQUIRE)
