"""Fault suite, reports on damaged sweep directories: ``saht report`` lists every damaged, copied
or mismatched run with its reason and leaves it out (never uses it silently), writes nothing
outside its directory, and ``saht plot`` refuses such a run in one line. A sweep started again on
a damaged directory reruns what is damaged and records each failure."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from test_faults_support import arm_run, copy_run, saht_cli, snapshot, write_plugin

from saht.runs import rundir
from saht.core.errors import RunDirectoryError

SEEDS = (0, 1, 2)
VICTIM = "simple-arm__random__1"


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _name(learner: str, seed: int) -> str:
    return f"simple-arm__{learner}__{seed}"


def _arm(out: Path, learner: str, seed: int, *extra, episodes: int = 60) -> None:
    args = arm_run(out, *extra, episodes=episodes, seed=seed)
    args[args.index("--learner") + 1] = learner
    assert saht_cli(*args).code == 0


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A sweep directory of tiny runs: 2 learners × 3 seeds of the 3-joint arm."""
    root = tmp_path_factory.mktemp("sweep") / "S"
    for learner in ("random", "random-goal"):
        for seed in SEEDS:
            _arm(root / "runs" / _name(learner, seed), learner, seed)
    return root


@pytest.fixture(scope="module")
def longer(tmp_path_factory):
    """The victim's run with another budget (80 episodes)."""
    out = tmp_path_factory.mktemp("longer") / "run"
    _arm(out, "random", 1, episodes=80)
    return out


def _text(path: Path, edit) -> None:
    path.write_text(edit(path.read_text()))


def _json(path: Path, edit) -> None:
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data, indent=2))


def _replace_row(run: Path, index: int, column: int, value: str) -> None:
    lines = (run / "evaluation.csv").read_text().splitlines()
    fields = lines[index].split(",")
    fields[column] = value
    lines[index] = ",".join(fields)
    (run / "evaluation.csv").write_text("\n".join(lines) + "\n")


def _copy_over(sweep: Path, source: str, target: str) -> None:
    shutil.rmtree(sweep / "runs" / target)
    copy_run(sweep / "runs" / source, sweep / "runs" / target)


def _reseal_summary(run: Path) -> None:
    config = json.loads((run / "config.json").read_text())
    _json(
        run / "summary.json",
        lambda s: s.update(seed=config["run"]["seed"], config_sha256=rundir.run_fingerprint(config)),
    )


#: name → (damage to the victim's directory, words of the reason in report.md)
DAMAGES = {
    "evaluation-truncated-row": (
        lambda r, s: _text(r / "evaluation.csv", lambda t: t[:-4]),
        "incomplete row",
    ),
    "evaluation-header-only": (
        lambda r, s: _text(r / "evaluation.csv", lambda t: t.splitlines()[0] + "\n"),
        "no evaluation rows",
    ),
    "evaluation-empty": (lambda r, s: (r / "evaluation.csv").write_text(""), "incomplete row"),
    "evaluation-missing": (lambda r, s: (r / "evaluation.csv").unlink(), "cannot read evaluation file"),
    "evaluation-binary": (
        lambda r, s: (r / "evaluation.csv").write_bytes(b"\xff\xfe\x00\x01\n"),
        "not UTF-8",
    ),
    "evaluation-utf-16": (
        lambda r, s: (r / "evaluation.csv").write_bytes((r / "evaluation.csv").read_text().encode("utf-16")),
        "not UTF-8",
    ),
    "evaluation-nan": (lambda r, s: _replace_row(r, 2, 2, "nan"), "mean_error is 'nan'"),
    "evaluation-error-4.5": (lambda r, s: _replace_row(r, 2, 2, "4.5"), "lies outside [0, 1]"),
    "evaluation-error-26": (lambda r, s: _replace_row(r, 4, 2, "26"), "lies outside [0, 1]"),
    "evaluation-negative": (lambda r, s: _replace_row(r, 3, 2, "-0.1"), "lies outside [0, 1]"),
    "evaluation-raw-negative": (lambda r, s: _replace_row(r, 3, 3, "-2"), "is negative"),
    "evaluation-text": (lambda r, s: _replace_row(r, 2, 2, "small"), "is not a number"),
    "evaluation-empty-value": (lambda r, s: _replace_row(r, 2, 3, ""), "is not a number"),
    "evaluation-episode-text": (lambda r, s: _replace_row(r, 2, 0, "twenty"), "is not an integer"),
    "evaluation-extra-field": (lambda r, s: _replace_row(r, 2, 3, "0.1,0.2"), "fields, not 8"),
    "evaluation-missing-evaluation": (
        lambda r, s: _text(
            r / "evaluation.csv", lambda t: "".join(t.splitlines(True)[:2] + t.splitlines(True)[3:])
        ),
        "lacks or adds evaluations",
    ),
    "evaluation-out-of-order": (
        lambda r, s: _text(
            r / "evaluation.csv",
            lambda t: "".join(
                [*t.splitlines(True)[:2], *t.splitlines(True)[2:4][::-1], *t.splitlines(True)[4:]]
            ),
        ),
        "comes after",
    ),
    "evaluation-ends-early": (
        lambda r, s: _text(r / "evaluation.csv", lambda t: "".join(t.splitlines(True)[:-1])),
        "ends at episode 40, not at 60",
    ),
    "evaluation-wrong-header": (
        lambda r, s: _text(r / "evaluation.csv", lambda t: t.replace("mean_error", "error", 1)),
        "does not start with the header",
    ),
    "summary-binary": (lambda r, s: (r / "summary.json").write_bytes(b"\x00\x9f\x92\x96"), "not UTF-8"),
    "summary-truncated": (
        lambda r, s: _text(r / "summary.json", lambda t: t[: len(t) // 2]),
        "not valid JSON",
    ),
    "summary-list": (lambda r, s: (r / "summary.json").write_text("[]"), "not a saht summary"),
    "summary-empty-object": (lambda r, s: (r / "summary.json").write_text("{}"), "not a saht summary"),
    "summary-deep": (
        lambda r, s: (r / "summary.json").write_text("[" * 100_000 + "]" * 100_000),
        "nested too deeply",
    ),
    "summary-episodes": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update(episodes=3000)),
        "3000 episodes",
    ),
    "summary-seed": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update(seed=9)),
        "summary.json is of seed 9",
    ),
    "summary-env": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update(env="playground")),
        "summary.json is of env",
    ),
    "summary-final-error": (
        lambda r, s: _json(r / "summary.json", lambda d: d["final_error"].update(hand=0.5)),
        "final error of 'hand' is not",
    ),
    "summary-test-sets": (
        lambda r, s: _json(r / "summary.json", lambda d: d["final_error"].update(door=0.5)),
        "other test sets",
    ),
    "summary-eval-budget-key": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update({"eval_bud et": d.pop("eval_budget")})),
        "eval_budget None",
    ),
    "summary-eval-budget-value": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update(eval_budget=0)),
        "eval_budget 0, not an integer >= 1",
    ),
    "summary-config-hash": (
        lambda r, s: _json(r / "summary.json", lambda d: d.update(config_sha256="0" * 64)),
        "another configuration",
    ),
    "config-env-traversal": (
        lambda r, s: _json(r / "config.json", lambda d: d["run"].update(env="../../x")),
        "not a valid name",
    ),
    "config-learner-slash": (
        lambda r, s: _json(r / "config.json", lambda d: d["run"].update(learner="a/../../b")),
        "not a valid name",
    ),
    "config-env-absolute": (
        lambda r, s: _json(r / "config.json", lambda d: d["run"].update(env="/tmp/saht-evil")),
        "not a valid name",
    ),
    "config-seed-negative": (
        lambda r, s: _json(r / "config.json", lambda d: d["run"].update(seed=-1)),
        "seed -1",
    ),
    "config-seed-text": (
        lambda r, s: _json(r / "config.json", lambda d: d["run"].update(seed="1")),
        "seed '1'",
    ),
    "config-missing": (lambda r, s: (r / "config.json").unlink(), "cannot read run configuration"),
    "config-garbage": (lambda r, s: (r / "config.json").write_text("{garbage"), "not valid JSON"),
    "config-edited-resolved": (
        lambda r, s: _json(r / "config.json", lambda d: d["resolved"]["env"]["params"].update(noise=0.5)),
        "another configuration",
    ),
    "episodes-truncated": (
        lambda r, s: _text(r / "episodes.csv", lambda t: t[:-3]),
        "episodes.csv ends in an incomplete",
    ),
    "episodes-rows-missing": (
        lambda r, s: _text(r / "episodes.csv", lambda t: "".join(t.splitlines(True)[:-5])),
        "episodes.csv has 55 rows, not 60",
    ),
    "chosen-lengths-truncated": (
        lambda r, s: _text(r / "chosen_lengths.csv", lambda t: t[:-2]),
        "chosen_lengths.csv ends in an incomplete",
    ),
    "unfinished": (lambda r, s: (r / "summary.json").unlink(), "not finished"),
    "failed": (
        lambda r, s: (
            (r / "summary.json").unlink(),
            (r / "error.json").write_text('{"type": "X", "message": "boom"}'),
        ),
        "failed: X: boom",
    ),
    "copy-over-another-seed": (lambda r, s: _copy_over(s, _name("random", 0), VICTIM), "a copy of"),
    "copy-with-seed-edited": (
        lambda r, s: (
            _copy_over(s, _name("random", 0), VICTIM),
            _json(r / "config.json", lambda d: d["run"].update(seed=1)),
        ),
        "summary.json is of seed 0",
    ),
    "copy-with-seed-and-summary-edited": (
        lambda r, s: (
            _copy_over(s, _name("random", 0), VICTIM),
            _json(r / "config.json", lambda d: d["run"].update(seed=1)),
            _reseal_summary(r),
        ),
        "a copy of",
    ),
}


def _report(sweep: Path, figures: bool = False) -> str:
    result = saht_cli("report", sweep, *([] if figures else ["--no-figures"]))
    assert result.code == 0 and result.lines == [str(sweep / "report" / "report.md")], result.err
    return (sweep / "report" / "report.md").read_text()


def _left_out(markdown: str) -> dict[str, str]:
    section = markdown.split("## Runs left out", 1)[1] if "## Runs left out" in markdown else ""
    return dict(line[2:].split(": ", 1) for line in section.splitlines() if line.startswith("- "))


@pytest.mark.parametrize("name", sorted(DAMAGES))
def test_a_damaged_run_is_left_out_with_its_reason(name, sweep, tmp_path):
    s = tmp_path / "S"
    shutil.copytree(sweep, s)
    damage, words = DAMAGES[name]
    damage(s / "runs" / VICTIM, s)
    outside = snapshot(tmp_path)
    markdown = _report(s)
    left = _left_out(markdown)
    assert words in left[VICTIM], left
    assert "(n=2)" in markdown and "(n=3)" in markdown  # the victim's learner has one seed fewer
    after = snapshot(tmp_path)
    new = {k for k in after if k not in outside}
    assert all(k.startswith("S/report") for k in new), new
    assert {k: v for k, v in after.items() if not k.startswith("S/report")} == outside
    others = [s / "runs" / _name("random", seed) for seed in (0, 2)]
    plot = saht_cli("plot", s / "runs" / VICTIM, *others, "--out", tmp_path / "f.png")
    plot.one_line_error(2)
    assert not (tmp_path / "f.png").exists()


def test_a_copy_of_a_run_under_another_name_counts_once(sweep, tmp_path):
    s = tmp_path / "S"
    shutil.copytree(sweep, s)
    copy_run(s / "runs" / _name("random", 0), s / "runs" / "copied-by-hand")
    markdown = _report(s)
    assert "a copy of simple-arm__random__0" in _left_out(markdown)["copied-by-hand"]
    assert "(n=4)" not in markdown


def test_runs_ending_at_another_episode_are_not_compared_as_final(sweep, longer, tmp_path):
    s = tmp_path / "S"
    shutil.copytree(sweep, s)
    shutil.rmtree(s / "runs" / VICTIM)
    copy_run(longer, s / "runs" / VICTIM)
    left = _left_out(_report(s))
    assert "ends at episode 80; the other runs of simple-arm end at episode 60" in left[VICTIM]
    line = saht_cli(
        "plot", s / "runs" / VICTIM, s / "runs" / _name("random", 0), "--out", tmp_path / "f.png"
    ).one_line_error(2)
    assert "end at different episodes" in line or "ends at episode" in line


def test_nothing_is_written_outside_the_report_whatever_the_names(sweep, tmp_path):
    s = tmp_path / "deep" / "down" / "S"
    shutil.copytree(sweep, s)
    for i, name in enumerate(["../../x", "../../../escape", "/tmp/saht-abs", "a/b"]):
        run = s / "runs" / _name("random-goal", SEEDS[i % 3])
        _json(run / "config.json", lambda d, n=name: d["run"].update(env=n))
        _reseal_summary(run)
    before = snapshot(tmp_path)
    _report(s, figures=True)
    new = {k for k in snapshot(tmp_path) if k not in before}
    assert new and all(k.startswith("deep/down/S/report") for k in new), new
    assert not Path("/tmp/saht-abs.png").exists()


def test_a_sweep_with_no_usable_run_is_one_line(sweep, tmp_path):
    s = tmp_path / "S"
    shutil.copytree(sweep, s)
    for run in (s / "runs").iterdir():
        (run / "summary.json").write_text("garbage")
    line = saht_cli("report", s).one_line_error(2)
    assert "no finished run to report" in line and "damaged" in line
    assert not (s / "report").exists()


@pytest.mark.parametrize(
    "argv_tail",
    [
        ["--out", "f.xyz"],
        ["--out", "f"],
        ["--out", "."],
        ["--out", "f.pgf"],
        ["--log", "--out", "nodir/../f.bmp"],
    ],
    ids=["xyz", "no-suffix", "a-directory", "pgf", "bmp"],
)
def test_plot_refuses_an_unknown_figure_format_in_one_line(argv_tail, sweep, tmp_path):
    runs = [sweep / "runs" / _name("random", s) for s in SEEDS]
    before = snapshot(tmp_path)
    line = saht_cli("plot", *runs, *argv_tail).one_line_error(2)
    assert "--out" in line
    assert snapshot(tmp_path) == before


def test_plot_refuses_the_same_run_twice_and_unfinished_runs(sweep, tmp_path):
    run = sweep / "runs" / _name("random", 0)
    line = saht_cli("plot", run, run, "--out", tmp_path / "f.png").one_line_error(2)
    assert "a copy of" in line
    assert "not finished" in saht_cli("plot", tmp_path, "--out", tmp_path / "g.png").one_line_error(2)
    assert not (tmp_path / "f.png").exists() and not (tmp_path / "g.png").exists()


FILES = ["evaluation.csv", "summary.json", "config.json", "episodes.csv", "chosen_lengths.csv"]


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@example(file="chosen_lengths.csv", how="insert", where=1.0, byte=1)  # "1\x01" as a length
@example(file="episodes.csv", how="insert", where=0.5, byte=ord("x"))
@example(file="episodes.csv", how="insert", where=0.5, byte=ord("\r"))  # a carriage return mid-row
@example(file="evaluation.csv", how="flip", where=0.5, byte=ord("\r"))
@example(file="summary.json", how="flip", where=0.2890625, byte=32)  # the eval_budget key
@given(
    file=st.sampled_from(FILES),
    how=st.sampled_from(["truncate", "flip", "insert"]),
    where=st.floats(0, 1),
    byte=st.integers(0, 255),
)
def test_property_any_damage_is_left_out_or_harmless(file, how, where, byte, sweep, tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("damage")
    s = tmp_path / "S"
    shutil.copytree(sweep, s)
    path = s / "runs" / VICTIM / file
    data = bytearray(path.read_bytes())
    at = min(int(where * len(data)), len(data) - 1)
    if how == "truncate":
        data = data[:at]
    elif how == "flip":
        data[at] = byte if data[at] != byte else (byte + 1) % 256
    else:
        data.insert(at, byte)
    path.write_bytes(bytes(data))
    outside = snapshot(tmp_path)
    markdown = _report(s)
    left = _left_out(markdown)
    try:
        rundir.read_finished_run(s / "runs" / VICTIM)
        valid = True
    except RunDirectoryError:
        valid = False
    assert (VICTIM in left) == (not valid)
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if not k.startswith("S/report")} == outside


def test_a_sweep_started_again_on_a_damaged_directory(tmp_path):
    """Finished runs are skipped; a damaged one is run again; a foreign checkpoint and an
    environment failing its episodes are failed runs, each with its one-line error; the command
    ends with one line and exit status 1."""
    plugin = write_plugin(tmp_path)
    spec = {
        "env": ["simple-arm", "faulty-lamp"],
        "env_config": {"simple-arm": "low_dimensional"},
        "env_params": {"faulty-lamp": {"fault": "execute:raise", "after": 150, "n_test_goals": 4}},
        "learners": ["random"],
        "seeds": [0, 1, 2],
        "episodes": 300,
        "eval_every": 100,
        "checkpoint_every": 100,
        "imports": [str(plugin)],
    }
    (tmp_path / "sweep.json").write_text(json.dumps(spec))
    out = tmp_path / "S"
    runs = out / "runs"
    for seed in (0, 1, 2):
        argv = arm_run(
            runs / f"simple-arm__random__{seed}", "--import", plugin, "--checkpoint-every", "100", seed=seed
        )
        argv[argv.index("--episodes") + 1], argv[argv.index("--eval-every") + 1] = "300", "100"
        assert saht_cli(*argv).code == 0
    (runs / "simple-arm__random__1" / "summary.json").write_text("garbage")
    victim = runs / "simple-arm__random__2"
    (victim / "summary.json").unlink()
    other = tmp_path / "other"
    assert saht_cli(*arm_run(other, "--checkpoint-every", "100", episodes=300, seed=7)).code == 0
    for suffix in (".json", ".npz"):
        shutil.copy(other / "checkpoints" / f"ckpt-000000300{suffix}", victim / "checkpoints")
    finished = snapshot(runs / "simple-arm__random__0")
    result = saht_cli(
        "sweep", "--file", tmp_path / "sweep.json", "--out", out, "--workers", "1", "--no-progress"
    )
    assert result.code == 1 and len(result.lines) == 1, result.err
    status = {r["name"]: r for r in json.loads((out / "sweep.json").read_text())["runs"]}
    assert status["simple-arm__random__0"]["status"] == "skipped"
    assert snapshot(runs / "simple-arm__random__0") == finished
    assert status["simple-arm__random__1"]["status"] == "done"
    assert rundir.read_finished_run(runs / "simple-arm__random__1").seed == 1
    assert status["simple-arm__random__2"]["status"] == "failed"
    assert "of another run (seed 7" in status["simple-arm__random__2"]["error"]
    for seed in (0, 1, 2):
        lamp = status[f"faulty-lamp__random__{seed}"]
        assert lamp["status"] == "failed" and lamp["error"].startswith("TooManyFailures:")


def test_two_learners_with_identical_results_are_not_copies(sweep):
    run = rundir.read_finished_run(sweep / "runs" / _name("random", 0))
    config = json.loads(json.dumps(run.config))
    config["run"]["learner"] = config["resolved"]["learner"]["name"] = "chime"
    other = dataclasses.replace(run, path=run.path.with_name("chime-twin"), config=config)
    assert other.results_sha256 == run.results_sha256 and other.setup != run.setup
    kept, left = rundir.comparable_runs([run, other])
    assert len(kept) == 2 and left == []
    copy = dataclasses.replace(
        run,
        path=run.path.with_name("edited-seed"),
        config={**run.config, "run": {**run.config["run"], "seed": 7}},
    )
    kept, left = rundir.comparable_runs([run, copy])
    assert kept == [run] and "a copy of" in left[0][1]
