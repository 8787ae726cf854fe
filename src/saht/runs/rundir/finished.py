"""Finished runs: read one and check every part of it, and keep, of several, those that may be
compared (one per run identity, the same end per environment)."""

from __future__ import annotations

import csv
import hashlib
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from saht.core.errors import RunDirectoryError
from saht.core.files import canonical_json, json_default, read_regular, safe_name
from saht.runs.config import RunConfig, replacements, run_fingerprint, run_name
from saht.runs.rundir.layout import (
    CHOSEN_LENGTH_COLUMNS,
    COVERAGE_COLUMNS,
    EPISODE_COLUMNS,
    EVALUATION_COLUMNS,
    read_json,
    read_text,
)

__all__ = [
    "FinishedRun",
    "comparable_runs",
    "read_evaluation",
    "read_evaluation_rows",
    "read_evaluation_table",
    "read_finished_run",
]


# -- finished runs --------------------------------------------------------------------------------
@dataclass(frozen=True)
class FinishedRun:
    """A finished run, read and checked by :func:`read_finished_run`.

    Attributes:
        path: the run directory.
        config: ``config.json``.
        summary: ``summary.json``.
        rows: ``evaluation.csv`` as ``(episode, test set, mean error, mean raw error)`` rows.
        fingerprint: :func:`run_fingerprint` of the configuration.
        results_sha256: SHA-256 of ``evaluation.csv`` (two runs with the same are one run).
        primitives: per row, the primitives executed by learning before that evaluation (None
            in runs written before they were counted).
        coverage: per row, ``(coverage, kl_coverage)`` of its test set's outcome space (NaN
            where undefined; None in runs written before coverage was recorded).
    """

    path: Path
    config: dict[str, Any]
    summary: dict[str, Any]
    rows: tuple[tuple[int, str, float, float], ...]
    fingerprint: str
    results_sha256: str
    primitives: tuple[int | None, ...] = ()
    coverage: tuple[tuple[float, float] | None, ...] = ()

    @property
    def budget(self) -> tuple[str, int]:
        """The run's budget: ``("episodes", N)`` or ``("primitives", N)``."""
        run = self.config["run"]
        if run.get("primitives") is not None:
            return "primitives", run["primitives"]
        return "episodes", run["episodes"]

    @property
    def eval_budget(self) -> int | None:
        """K, the most primitives of one test-goal attempt in this run's evaluation (the
        run's ``eval_budget``, else what ``summary.json`` says the learner used; None in runs
        written before it was recorded)."""
        given = self.config["run"].get("eval_budget")
        return given if given is not None else self.summary.get("eval_budget")

    @property
    def env(self) -> str:
        """The run's environment name."""
        return self.config["run"]["env"]

    @property
    def learner(self) -> str:
        """The run's learner name."""
        return self.config["run"]["learner"]

    @property
    def seed(self) -> int:
        """The run's seed."""
        return self.config["run"]["seed"]

    @property
    def final_episode(self) -> int:
        """The episode of the last evaluation."""
        return self.rows[-1][0]

    @property
    def name(self) -> str:
        """The default name of the run's directory (:func:`saht.runs.experiment.run_name`):
        ``ENV__LEARNER__SEED``, with ``__HASH`` when a parameter is not at its default."""
        run = self.config["run"]
        keys = ("env", "env_config", "env_params", "learner", "learner_params", "seed")
        return run_name(RunConfig(**{k: run[k] for k in keys if k in run}))

    @property
    def setup(self) -> tuple[str, str, str, str]:
        """What runs that may be averaged together share (all but the seed): ``(env, its
        resolved configuration, learner, its resolved parameters)``, the configurations as
        canonical JSON (those of ``config.json``'s ``resolved`` section, else of its ``run``); a
        name an import registered in place of another's is ``NAME replaced by ORIGIN``
        (:func:`saht.runs.config.replacements`), so such runs are never averaged with genuine
        ones and reports name them so."""
        run, resolved = self.config["run"], self.config.get("resolved")
        resolved = resolved if isinstance(resolved, dict) else {}

        def params(kind: str, fallback: str) -> str:
            section = resolved.get(kind)
            value = section.get("params") if isinstance(section, dict) else None
            if value is None:
                value = {"preset": run.get("env_config"), "params": run.get(fallback)}
            return canonical_json(json.loads(json.dumps(value, default=json_default)))

        replaced = replacements(self.config)
        env, learner = replaced.get("env", self.env), replaced.get("learner", self.learner)
        return (env, params("env", "env_params"), learner, params("learner", "learner_params"))


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _check_config(config: Any) -> dict[str, Any]:
    run = config.get("run") if isinstance(config, dict) else None
    if not isinstance(run, dict):
        raise RunDirectoryError("config.json holds no run configuration")
    for key in ("env", "learner"):
        if not safe_name(run.get(key)):
            raise RunDirectoryError(f"config.json names {key} {run.get(key)!r}, which is not a valid name")
    if not _is_int(run.get("seed")) or run["seed"] < 0:
        raise RunDirectoryError(f"config.json has seed {run.get('seed')!r}, not an integer >= 0")
    for budget, other in (("episodes", "primitives"), ("eval_every", "eval_every_primitives")):
        key = budget if run.get(other) is None else other
        if not _is_int(run.get(key)) or run[key] < 1:
            raise RunDirectoryError(f"config.json has {key} {run.get(key)!r}, not an integer >= 1")
    return config


def _check_summary(summary: Any, config: dict[str, Any], fingerprint: str) -> dict[str, Any]:
    run = config["run"]
    if not isinstance(summary, dict) or not isinstance(summary.get("final_error"), dict):
        raise RunDirectoryError("summary.json is not a saht summary")
    episodes = run.get("episodes")
    if not _is_int(summary.get("episodes")) or episodes not in (None, summary["episodes"]):
        raise RunDirectoryError(
            f"summary.json says {summary.get('episodes')!r} episodes, config.json {episodes}"
        )
    if run.get("primitives") is not None and not (
        _is_int(summary.get("primitives")) and summary["primitives"] >= run["primitives"]
    ):
        raise RunDirectoryError(
            f"summary.json says {summary.get('primitives')!r} primitives, config.json's budget is "
            f"{run['primitives']}"
        )
    for key in ("env", "learner", "seed"):
        if summary.get(key) != run[key]:
            raise RunDirectoryError(
                f"summary.json is of {key} {summary.get(key)!r}, config.json of {run[key]!r}"
            )
    if summary.get("config_sha256", fingerprint) != fingerprint:
        raise RunDirectoryError("summary.json is of another configuration than config.json")
    _check_summary_budget(summary, run.get("eval_budget"))
    return summary


def _check_summary_budget(summary: dict[str, Any], given: int | None) -> None:
    """The evaluation budget K that summary.json records: an integer >= 1, the one config.json
    gives if it gives one. saht records it beside ``evaluation_primitives`` (both or neither:
    runs older than the two have neither), so a damaged key is not read as an unknown K."""
    recorded = summary.get("eval_budget")
    if "evaluation_primitives" not in summary and "eval_budget" not in summary:
        return
    if not _is_int(recorded) or recorded < 1:
        raise RunDirectoryError(f"summary.json has eval_budget {recorded!r}, not an integer >= 1")
    if given is not None and recorded != given:
        raise RunDirectoryError(f"summary.json says eval_budget {recorded}, config.json {given}")


def _number(text: str, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RunDirectoryError(f"evaluation.csv line {line}: {column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise RunDirectoryError(f"evaluation.csv line {line}: {column} is {text!r}")
    return value


def _coverage(fields: list[str], line: int) -> tuple[float, float] | None:
    """``(coverage, kl_coverage)`` of a row that has them (an empty field: NaN, undefined)."""
    if not fields:
        return None
    cover, kl = (
        math.nan if not f else _number(f, line, name)
        for f, name in zip(fields, COVERAGE_COLUMNS, strict=True)
    )
    if not (math.isnan(cover) or 0.0 <= cover <= 1.0) or kl < 0:
        raise RunDirectoryError(f"evaluation.csv line {line}: coverage {fields} lies outside its range")
    return cover, kl


def _row(fields: list[str], line: int, width: int) -> tuple[int, str, float, float, int | None, tuple | None]:
    if len(fields) != width:
        raise RunDirectoryError(f"evaluation.csv line {line} has {len(fields)} fields, not {width}")
    episode, test_set, error, raw = fields[:4]
    counts = fields[4:6]
    if not all(c.isascii() and c.isdigit() for c in counts):
        raise RunDirectoryError(f"evaluation.csv line {line}: primitive counts {counts} are not counts")
    if not episode.isdigit():
        raise RunDirectoryError(f"evaluation.csv line {line}: episode {episode!r} is not an integer")
    if not test_set:
        raise RunDirectoryError(f"evaluation.csv line {line} names no test set")
    value = _number(error, line, "mean_error")
    if not 0.0 <= value <= 1.0:
        raise RunDirectoryError(f"evaluation.csv line {line}: mean_error {error} lies outside [0, 1]")
    raw_value = _number(raw, line, "mean_raw_error")
    if raw_value < 0:
        raise RunDirectoryError(f"evaluation.csv line {line}: mean_raw_error {raw} is negative")
    cover = _coverage(fields[6:], line)
    return int(episode), test_set, value, raw_value, int(counts[0]) if counts else None, cover


def read_evaluation_rows(path: Path) -> tuple[tuple[int, str, float, float], ...]:
    """``evaluation.csv``'s rows as ``(episode, test set, mean error, mean raw error)``, each
    checked (see :func:`read_evaluation`)."""
    return read_evaluation(path)[0]


def read_evaluation(path: Path) -> tuple[tuple[tuple[int, str, float, float], ...], tuple[int | None, ...]]:
    """``evaluation.csv``'s rows and, per row, the primitives executed by learning before that
    evaluation (None in runs written before they were counted); see :func:`read_evaluation_table`."""
    return read_evaluation_table(path)[:2]


def read_evaluation_table(path: Path) -> tuple[tuple, tuple, tuple]:
    """``evaluation.csv``'s rows, per row the primitives executed by learning before that
    evaluation (None in runs written before they were counted) and per row its ``(coverage,
    kl_coverage)`` (None in runs written before coverage was recorded), each row checked: complete
    (the file ends with a line end), its fields, an integer episode, errors that are numbers
    (``mean_error`` in [0, 1]), counts, every evaluation with the same test sets, episodes in
    order.

    Raises:
        RunDirectoryError: naming the line and what is wrong.
    """
    text = read_text(path, "evaluation file")
    if not text.endswith("\n"):
        raise RunDirectoryError("evaluation.csv ends in an incomplete row")
    lines = text[:-1].split("\n")
    if lines[0] not in {",".join(EVALUATION_COLUMNS[:n]) for n in (4, 6, len(EVALUATION_COLUMNS))}:
        raise RunDirectoryError(
            f"evaluation.csv does not start with the header {','.join(EVALUATION_COLUMNS)}"
        )
    if len(lines) < 2:
        raise RunDirectoryError("evaluation.csv has no evaluation rows")
    width = lines[0].count(",") + 1
    parsed = [_row(fields, i + 2, width) for i, fields in enumerate(_csv_rows(lines[1:], path.name))]
    rows = tuple(row[:4] for row in parsed)
    _check_evaluations(rows)
    return rows, tuple(row[4] for row in parsed), tuple(row[5] for row in parsed)


def _check_evaluations(rows: tuple[tuple[int, str, float, float], ...]) -> None:
    groups: dict[int, list[str]] = {}
    last = -1
    for episode, test_set, *_ in rows:
        if episode < last:
            raise RunDirectoryError(f"evaluation.csv: episode {episode} comes after episode {last}")
        last = episode
        groups.setdefault(episode, []).append(test_set)
    first = next(iter(groups.values()))
    if len(set(first)) != len(first):
        raise RunDirectoryError("evaluation.csv repeats a test set within one evaluation")
    for episode, names in groups.items():
        if names != first:
            raise RunDirectoryError(
                f"evaluation.csv: the evaluation at episode {episode} lacks or adds test sets"
            )


def _check_final(rows, summary: dict[str, Any], run: dict[str, Any]) -> None:
    episodes = summary["episodes"]
    if rows[-1][0] != episodes:
        raise RunDirectoryError(f"evaluation.csv ends at episode {rows[-1][0]}, not at {episodes}")
    done = list(dict.fromkeys(row[0] for row in rows))
    every = run.get("eval_every")
    if every is not None and done != sorted({*range(0, episodes, every), episodes}):
        raise RunDirectoryError(f"evaluation.csv lacks or adds evaluations (every {every} episodes expected)")
    if every is None and done[0] != 0:
        raise RunDirectoryError("evaluation.csv does not start with the evaluation at episode 0")
    final = {name: error for episode, name, error, _ in rows if episode == episodes}
    written = summary["final_error"]
    if set(written) != set(final):
        raise RunDirectoryError("summary.json's final errors are of other test sets than evaluation.csv's")
    for name, error in final.items():
        value = written[name]
        if not isinstance(value, (int, float)) or not math.isclose(value, error, rel_tol=1e-6, abs_tol=1e-9):
            raise RunDirectoryError(f"summary.json's final error of {name!r} is not evaluation.csv's")


def _check_primitives(
    rows, primitives: tuple[int | None, ...], lengths: list[int] | None, summary: dict, run: dict
) -> None:
    """The primitive counts of ``evaluation.csv`` (runs that have them): one per evaluation, 0
    at episode 0, never decreasing, the last one ``summary.json``'s; with ``episodes.csv``'s
    policy lengths (``lengths``), each is the sum of the lengths of the episodes before it, and
    a run evaluated every M primitives has an evaluation after exactly the episodes that cross
    a multiple of M (a lost or an added row, or an edited count, is damage)."""
    if not primitives or None in primitives:
        return  # written before primitives were counted
    counts: dict[int, int] = {}
    for (episode, *_), count in zip(rows, primitives, strict=True):
        if counts.setdefault(episode, count) != count:
            raise RunDirectoryError(
                f"evaluation.csv: the evaluation at episode {episode} has two primitive counts"
            )
    done, values = list(counts), list(counts.values())
    if done[0] == 0 and values[0] != 0:
        raise RunDirectoryError(
            f"evaluation.csv: the evaluation at episode 0 counts {values[0]} primitives, not 0"
        )
    if any(later < earlier for earlier, later in zip(values, values[1:], strict=False)):
        raise RunDirectoryError("evaluation.csv: its primitive counts decrease")
    said = summary.get("primitives")
    if _is_int(said) and said != values[-1]:
        raise RunDirectoryError(
            f"summary.json says {said} primitives, evaluation.csv's last evaluation {values[-1]}"
        )
    if lengths is None:
        return
    before = [0]
    for length in lengths:
        before.append(before[-1] + length)
    for episode, count in counts.items():
        if episode >= len(before) or before[episode] != count:
            raise RunDirectoryError(
                f"evaluation.csv: the evaluation at episode {episode} counts {count} primitives; the "
                f"episodes before it in episodes.csv executed {before[min(episode, len(before) - 1)]}"
            )
    every = run.get("eval_every_primitives")
    if _is_int(every) and every > 0:
        crossing = [e for e in range(1, len(before)) if before[e] // every > before[e - 1] // every]
        if done != sorted({0, *crossing, len(before) - 1}):
            raise RunDirectoryError(
                f"evaluation.csv lacks or adds evaluations (every {every} primitives expected)"
            )


def _csv_rows(lines: list[str], name: str) -> list[list[str]]:
    """The fields of ``lines`` of a run's CSV file; what the csv module cannot parse (a carriage
    return or another byte saht never writes inside a row) is damage, said in one line."""
    try:
        return list(csv.reader(lines))
    except csv.Error as err:
        raise RunDirectoryError(f"{name} is damaged: {err}") from None


def _policy_lengths(path: Path) -> list[int] | None:
    """``episodes.csv``'s policy length per episode (None without the file; checked by
    :func:`_check_table` first)."""
    if not path.exists():
        return None
    lines = read_text(path, "run file")[:-1].split("\n")
    column = next(csv.reader(lines[:1])).index("policy_length")
    return [int(fields[column]) for fields in csv.reader(lines[1:])]


def _check_table(
    path: Path,
    header: tuple[str, ...],
    rows: int | None = None,
    more: str = "",
    counts: tuple[str, ...] = (),
) -> None:
    """A per-run CSV file other than evaluation.csv, if present: complete rows, its header, and
    ``rows`` rows when given (runs from before the file existed have none). ``more``: the header
    may go on with further columns, the first named ``more`` (episodes.csv's goal and outcomes,
    which runs from before they were recorded lack). The columns ``counts`` hold non-negative
    integers in every row."""
    if not path.exists():
        return
    text = read_text(path, "run file")
    if not text.endswith("\n"):
        raise RunDirectoryError(f"{path.name} ends in an incomplete row")
    lines = text[:-1].split("\n")
    names = next(iter(_csv_rows(lines[:1], path.name)), [])
    extra = names[len(header) :]
    if tuple(names[: len(header)]) != header or (extra and (not more or extra[0] != more)):
        raise RunDirectoryError(f"{path.name} does not start with the header {','.join(header)}")
    if rows is not None and len(lines) - 1 != rows:
        raise RunDirectoryError(f"{path.name} has {len(lines) - 1} rows, not {rows}")
    columns = [names.index(name) for name in counts]
    for i, fields in enumerate(_csv_rows(lines[1:], path.name)):
        if len(fields) != len(names):
            raise RunDirectoryError(f"{path.name} line {i + 2} has {len(fields)} fields, not {len(names)}")
        for j in columns:
            if not (fields[j].isascii() and fields[j].isdigit()):
                raise RunDirectoryError(f"{path.name} line {i + 2}: {names[j]} is not a count: {fields[j]!r}")


def read_finished_run(path: Path) -> FinishedRun:
    """Read and check a finished run directory.

    Raises:
        RunDirectoryError: one line saying what is missing, damaged or inconsistent.
    """
    path = Path(path)
    if not (path / "summary.json").is_file():
        raise RunDirectoryError("not finished (no summary.json)")
    config = _check_config(read_json(path / "config.json", "run configuration"))
    fingerprint = run_fingerprint(config)
    summary = _check_summary(read_json(path / "summary.json", "run summary"), config, fingerprint)
    rows, primitives, coverage = read_evaluation_table(path / "evaluation.csv")
    _check_final(rows, summary, config["run"])
    counts = ("episode", "policy_length", "mode", "failed")
    _check_table(path / "episodes.csv", EPISODE_COLUMNS, summary["episodes"], "goal", counts)
    _check_primitives(rows, primitives, _policy_lengths(path / "episodes.csv"), summary, config["run"])
    lengths = ("episode", "goal_index", "length")
    _check_table(path / "chosen_lengths.csv", CHOSEN_LENGTH_COLUMNS, counts=lengths)
    digest = hashlib.sha256(read_regular(path / "evaluation.csv")).hexdigest()
    return FinishedRun(path, config, summary, rows, fingerprint, digest, primitives, coverage)


def _end(run: FinishedRun) -> tuple[str, int]:
    """Where a run ends: its final episode, or its primitive budget (its episodes vary)."""
    unit, value = run.budget
    return (unit, value) if unit == "primitives" else ("episodes", run.final_episode)


def _said(end: tuple[str, int]) -> str:
    unit, value = end
    return f"episode {value}" if unit == "episodes" else f"a budget of {value} primitives"


def comparable_runs(runs: list[FinishedRun]) -> tuple[list[FinishedRun], list[tuple[Path, str]]]:
    """Of several finished runs, those that may be compared, and each other one with the reason.

    A run identity (:attr:`FinishedRun.setup`, seed) counts once: a second directory with the
    same identity, or of the same setup with byte-identical results (a copy whose seed was
    edited; two learners that happen to give the same results are not copies), is a copy (the
    one whose directory is named after its run, with or without the parameters' hash, is kept,
    else the first). Per environment and budget unit, the runs compared end at the same point:
    the most common final episode, or primitive budget for runs budgeted in primitives (whose
    final episodes differ); runs ending elsewhere are left out. Runs of one environment in two
    budget units are both kept: comparing them is for :func:`saht.studies.plots.budget_note` to
    refuse, or to allow and say (``--allow-unequal-budgets``).
    """
    kept: list[FinishedRun] = []
    left: list[tuple[Path, str]] = []
    legacy = {id(r): f"{r.env}__{r.learner}__{r.seed}" for r in runs}  # names before the hash
    ordered = sorted(runs, key=lambda r: (r.path.name not in (r.name, legacy[id(r)]), str(r.path)))
    seen: dict[object, FinishedRun] = {}
    for run in ordered:
        twin = seen.get((run.setup, run.seed)) or seen.get((run.setup, run.results_sha256))
        if twin is not None:
            left.append((run.path, f"a copy of {twin.path.name} (same run or the same results)"))
            continue
        seen[(run.setup, run.seed)] = seen[(run.setup, run.results_sha256)] = run
        kept.append(run)
    final: dict[tuple[str, str], tuple[str, int]] = {}
    for key in dict.fromkeys((r.env, _end(r)[0]) for r in kept):
        counts = Counter(_end(r) for r in kept if (r.env, _end(r)[0]) == key)
        final[key] = max(counts, key=lambda e: (counts[e], e[1]))

    def end_of_others(r: FinishedRun) -> tuple[str, int]:
        return final[(r.env, _end(r)[0])]

    comparable = [r for r in kept if _end(r) == end_of_others(r)]
    left += [
        (r.path, f"ends at {_said(_end(r))}; the other runs of {r.env} end at {_said(end_of_others(r))}")
        for r in kept
        if _end(r) != end_of_others(r)
    ]
    order = {id(r): i for i, r in enumerate(runs)}
    return sorted(comparable, key=lambda r: order[id(r)]), left
