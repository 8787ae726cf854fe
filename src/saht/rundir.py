"""Run directories: what one holds, who may write it, how its outputs are replaced, and whether a
finished run in it can be trusted.

A run directory belongs to one run (one environment × learner × seed and its configuration):

- ``saht run`` refuses a directory that holds a run (any of :data:`RUN_ENTRIES`) unless told to
  overwrite it, which removes the old run whole (checkpoints and figures included) first;
- a process writing a run holds an exclusive ``fcntl.flock`` lock on ``RUN_DIR/.lock``
  (:func:`locked`): a second writer is refused. The kernel releases the lock when the process
  ends, however it ends, so a killed run never blocks its ``saht resume``;
- the outputs written at the end of a run (``chosen_lengths.csv``, ``models.json``, ``hierarchy.csv``,
  ``figures/``, ``final/``, ``summary.json``) are written into ``RUN_DIR/.staging/`` and moved into place only
  when all are complete, ``summary.json`` last (:func:`publish`): a run is finished exactly when
  its ``summary.json`` exists;
- :func:`read_finished_run` reads a finished run and checks every part of it (complete rows, the
  same run in ``config.json`` and ``summary.json``, errors inside [0, 1]), and
  :func:`comparable_runs` keeps, of several, those that may be compared (one per run identity,
  the same final episode per environment). Reports and figures read runs only through them.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import hashlib
import json
import math
import os
import shutil
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any


from saht.errors import RunDirectoryError
from saht.files import canonical_json, json_default, safe_name, write_atomic
from saht.learners.base import EPISODE_COLUMNS
from saht.run_config import RunConfig, replacements, run_fingerprint, run_name

__all__ = [
    "CHOSEN_LENGTH_COLUMNS",
    "EPISODE_COLUMNS",
    "EVALUATION_COLUMNS",
    "EVALUATION_ROW",
    "LIVE_OUTPUTS",
    "MANIFEST_NAME",
    "RUN_ENTRIES",
    "FinishedRun",
    "canonical_json",
    "check_output_path",
    "comparable_runs",
    "holds_run",
    "holds_saht_run",
    "locked",
    "publish",
    "describe",
    "json_default",
    "read_evaluation",
    "read_evaluation_rows",
    "read_finished_run",
    "read_json",
    "read_manifest",
    "record_outputs",
    "read_text",
    "refuse_if_locked",
    "refuse_unless_overwrite",
    "remove_run",
    "run_entries",
    "run_fingerprint",
    "safe_name",
    "staging",
    "system_error",
]

#: ``evaluation.csv``'s columns: per evaluation and test set, the episode, the mean errors, the
#: primitives executed by learning before it and those its attempts were charged.
EVALUATION_COLUMNS = (
    "episode",
    "subspace",
    "mean_error",
    "mean_raw_error",
    "primitives",
    "attempt_primitives",
)
#: What :attr:`FinishedRun.rows` holds of each row (also the whole header of runs written
#: before primitives were counted).
EVALUATION_ROW = EVALUATION_COLUMNS[:4]
CHOSEN_LENGTH_COLUMNS = ("episode", "test_set", "subspace", "goal_index", "length")
#: What a run writes in its directory; a directory holding any of them holds a run.
RUN_ENTRIES = (
    "config.json",
    "test_goals.npz",
    "evaluation.csv",
    "episodes.csv",
    "chosen_lengths.csv",
    "models.json",
    "hierarchy.csv",
    "interest.json",
    "summary.json",
    "error.json",
    "figures",
    "checkpoints",
    "final",
    "tensorboard",
)
LOCK_NAME = ".lock"
STAGING_NAME = ".staging"
#: The run's list of what it wrote (:func:`record_outputs`); ``--overwrite`` removes only that.
MANIFEST_NAME = ".saht-manifest.json"
#: What a run writes as it goes (its final outputs are recorded when they are published).
LIVE_OUTPUTS = (
    "config.json",
    "test_goals.npz",
    "evaluation.csv",
    "episodes.csv",
    "error.json",
    "checkpoints/ckpt-*",
)
#: The largest JSON or CSV file saht reads as an input (a larger one is refused, not read).
MAX_INPUT_BYTES = 256 * 2**20


def system_error(err: OSError, what: str) -> RunDirectoryError:
    """A one-line RunDirectoryError for an operating-system error, e.g. ``cannot write R/x.csv:
    No space left on device``."""
    reason = err.strerror or type(err).__name__
    where = f" {err.filename}" if err.filename else ""
    return RunDirectoryError(f"cannot {what}{where}: {reason}")


# -- reading inputs -------------------------------------------------------------------------------
def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of a file given to saht (at most :data:`MAX_INPUT_BYTES`).

    Raises:
        RunDirectoryError: missing, unreadable, a directory, too large, or not UTF-8 text.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as err:
        raise system_error(err, f"read {what}") from None
    if len(data) > MAX_INPUT_BYTES:
        raise RunDirectoryError(f"{what} {path} is larger than {MAX_INPUT_BYTES // 2**20} MiB")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise RunDirectoryError(f"{what} {path} is not UTF-8 text (byte {err.start})") from None
    if "\x00" in text:
        raise RunDirectoryError(f"{what} {path} is binary, not text")
    return text.removeprefix("\ufeff")


def read_json(path: Path, what: str) -> Any:
    """The JSON value of a UTF-8 file given to saht.

    Raises:
        RunDirectoryError: as :func:`read_text`, or the text is not JSON (or nested too deeply).
    """
    text = read_text(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise RunDirectoryError(f"{what} {path} is not valid JSON: {err}") from None
    except RecursionError:
        raise RunDirectoryError(f"{what} {path} is nested too deeply to be a saht file") from None


# -- ownership ------------------------------------------------------------------------------------
def check_output_path(path: Path) -> None:
    """Refuse an output directory that cannot be one: a file, under a file, or a name too long.

    Raises:
        RunDirectoryError: one line naming the path.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RunDirectoryError(f"{path} is a file, not a directory; choose another output directory")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise RunDirectoryError(f"{path}: {parent} is a file, not a directory")
            break
    if any(len(part.encode()) > 255 for part in path.parts):
        raise RunDirectoryError(f"{path}: a file name in it is longer than 255 bytes")


def run_entries(path: Path) -> list[str]:
    """The run files and directories present in ``path`` (see :data:`RUN_ENTRIES`)."""
    path = Path(path)
    if not path.is_dir():
        return []
    return [name for name in RUN_ENTRIES if os.path.lexists(path / name)]


def holds_run(path: Path) -> bool:
    """Whether ``path`` holds (part of) a run."""
    return bool(run_entries(path))


def describe(path: Path) -> str:
    """A few words on the run in ``path``: ``simple-arm × sagg-riac, seed 4, finished``."""
    try:
        run = json.loads((Path(path) / "config.json").read_text())["run"]
        what = f"{run['env']} × {run['learner']}, seed {run['seed']}"
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        what = ", ".join(run_entries(path))
    finished = (Path(path) / "summary.json").is_file()
    return f"{what}, {'finished' if finished else 'unfinished'}"


def refuse_if_locked(path: Path) -> None:
    """Refuse (without touching it) a directory that another process is writing now.

    Raises:
        RunDirectoryError: naming the process that holds the lock.
    """
    try:
        fd = os.open(Path(path) / LOCK_NAME, os.O_RDONLY)
    except OSError:
        return  # no lock file: nobody writes it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
        raise RunDirectoryError(
            f"{path} is being written by another saht process (pid {holder or '?'}); wait for it to end"
        ) from None
    finally:
        os.close(fd)


def read_manifest(path: Path) -> list[str] | None:
    """What the run in ``path`` wrote (:data:`MANIFEST_NAME`): paths relative to the directory,
    ``*`` standing for any name (``checkpoints/ckpt-*``); None when there is no manifest (no run,
    or a run written before manifests were kept).

    Raises:
        RunDirectoryError: the manifest is not a list of relative paths inside the directory.
    """
    file = Path(path) / MANIFEST_NAME
    if not os.path.lexists(file):
        return None
    entries = read_json(file, "run manifest")
    if not isinstance(entries, list) or not all(_inside_entry(e) for e in entries):
        raise RunDirectoryError(f"{file} is not a saht run manifest (a list of paths inside the run)")
    return entries


def _inside_entry(entry: Any) -> bool:
    parts = Path(entry).parts if isinstance(entry, str) and entry else ()
    return bool(parts) and not Path(entry).is_absolute() and ".." not in parts and "\x00" not in entry


def record_outputs(path: Path, entries: list[str] | tuple[str, ...]) -> None:
    """Add ``entries`` (paths relative to the run directory ``path``) to what its manifest says
    the run wrote, before they are written: ``--overwrite`` removes only those."""
    known = read_manifest(path) or []
    write_atomic(Path(path) / MANIFEST_NAME, lambda fh: json.dump(sorted({*known, *entries}), fh, indent=0))


def holds_saht_run(path: Path) -> bool:
    """Whether ``path`` holds a run saht wrote: a manifest, or (a run from before manifests) a
    ``config.json`` with a ``run`` section."""
    path = Path(path)
    if os.path.lexists(path / MANIFEST_NAME):
        return True
    try:
        return isinstance(read_json(path / "config.json", "run configuration").get("run"), dict)
    except (RunDirectoryError, AttributeError):
        return False


def refuse_unless_overwrite(path: Path, overwrite: bool, locked_here: bool = False) -> None:
    """Refuse (without touching it) a directory that holds a run, unless ``overwrite``, or that
    another process is writing, or that holds files named as a run's but no run saht wrote
    (``--overwrite`` removes only what a saht run wrote).

    Args:
        path: the directory.
        overwrite: accept a directory that holds a run.
        locked_here: this process holds the directory's lock (do not check it).

    Raises:
        RunDirectoryError: ``path`` is not a possible run directory, is being written, or holds
            a run.
    """
    check_output_path(path)
    if not locked_here:
        refuse_if_locked(path)
    if holds_run(path) and not holds_saht_run(path):
        raise RunDirectoryError(
            f"{path} holds {', '.join(run_entries(path))} but no run saht wrote (no {MANIFEST_NAME}, "
            "no run configuration); saht will not write or remove anything there: choose another --out"
        )
    if holds_run(path) and not overwrite:
        raise RunDirectoryError(
            f"{path} already holds a run ({describe(path)}); use --overwrite to replace it, "
            "saht resume to continue it, or another --out"
        )


def remove_run(path: Path) -> None:
    """Remove the run in ``path``: what its manifest says it wrote (and their temporary files),
    the directories that leaves empty, its staged outputs and the manifest; other files are left
    alone. A run from before manifests has every entry of :data:`RUN_ENTRIES` removed whole."""
    path = Path(path)
    entries = read_manifest(path)
    try:
        if entries is None:
            _remove_entries(path, RUN_ENTRIES)
        else:
            _remove_written(path, entries)
        _remove_entries(path, (STAGING_NAME, MANIFEST_NAME))
    except OSError as err:
        raise system_error(err, "remove the old run's") from None


def _remove_entries(path: Path, names: tuple[str, ...]) -> None:
    for name in names:
        entry = path / name
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        elif os.path.lexists(entry):
            entry.unlink()


def _remove_written(path: Path, entries: list[str]) -> None:
    """Remove the files matching the manifest's ``entries``, then their directories if empty."""
    parents = set()
    for entry in entries:
        for found in [*path.glob(entry), *path.glob(entry + ".tmp")]:
            if found.is_file() or found.is_symlink():
                found.unlink()
                parents.update(p for p in found.relative_to(path).parents if p != Path("."))
    for parent in sorted(parents, key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):  # not empty: it holds files the run did not write
            (path / parent).rmdir()


@contextmanager
def locked(path: Path) -> Iterator[Path]:
    """Hold the run directory's write lock (creating the directory) while the block runs.

    Raises:
        RunDirectoryError: another process holds the lock, or the directory cannot be written.
    """
    path = Path(path)
    check_output_path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise system_error(err, "write the run directory") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise system_error(err, "lock the run directory") from None
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise RunDirectoryError(
                f"{path} is being written by another saht process (pid {holder or '?'}); wait for it to end"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # releases the lock


def staging(path: Path) -> Path:
    """An empty directory beside the outputs where a run writes its final outputs."""
    stage = Path(path) / STAGING_NAME
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    return stage


def publish(path: Path, stage: Path) -> None:
    """Move every staged output into the run directory, replacing the old ones, ``summary.json``
    last; then remove the staging directory."""
    path = Path(path)
    record_outputs(path, [str(p.relative_to(stage)) for p in stage.rglob("*") if not p.is_dir()])
    for name in sorted((p.name for p in stage.iterdir()), key=lambda n: (n == "summary.json", n)):
        _move(stage / name, path / name)
    stage.rmdir()
    _fsync_directory(path)


def _move(source: Path, target: Path) -> None:
    """Move a staged output into place; a staged directory is merged file by file into one
    already there, so files the run did not write (a user's figure) stay."""
    if not source.is_dir() or not target.is_dir() or target.is_symlink():
        if source.is_dir() and os.path.lexists(target):
            target.unlink()
        os.replace(source, target)
        return
    for child in source.iterdir():
        _move(child, target / child.name)
    source.rmdir()


def _fsync_directory(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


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
    """

    path: Path
    config: dict[str, Any]
    summary: dict[str, Any]
    rows: tuple[tuple[int, str, float, float], ...]
    fingerprint: str
    results_sha256: str
    primitives: tuple[int | None, ...] = ()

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
        """The default name of the run's directory (:func:`saht.experiment.run_name`):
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
        (:func:`saht.run_config.replacements`), so such runs are never averaged with genuine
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
    return summary


def _number(text: str, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RunDirectoryError(f"evaluation.csv line {line}: {column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise RunDirectoryError(f"evaluation.csv line {line}: {column} is {text!r}")
    return value


def _row(fields: list[str], line: int, width: int) -> tuple[int, str, float, float, int | None]:
    if len(fields) != width:
        raise RunDirectoryError(f"evaluation.csv line {line} has {len(fields)} fields, not {width}")
    episode, test_set, error, raw = fields[:4]
    counts = fields[4:]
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
    return int(episode), test_set, value, raw_value, int(counts[0]) if counts else None


def read_evaluation_rows(path: Path) -> tuple[tuple[int, str, float, float], ...]:
    """``evaluation.csv``'s rows as ``(episode, test set, mean error, mean raw error)``, each
    checked (see :func:`read_evaluation`)."""
    return read_evaluation(path)[0]


def read_evaluation(path: Path) -> tuple[tuple[tuple[int, str, float, float], ...], tuple[int | None, ...]]:
    """``evaluation.csv``'s rows and, per row, the primitives executed by learning before that
    evaluation (None in runs written before they were counted), each row checked: complete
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
    if lines[0] not in (",".join(EVALUATION_COLUMNS), ",".join(EVALUATION_ROW)):
        raise RunDirectoryError(
            f"evaluation.csv does not start with the header {','.join(EVALUATION_COLUMNS)}"
        )
    if len(lines) < 2:
        raise RunDirectoryError("evaluation.csv has no evaluation rows")
    width = lines[0].count(",") + 1
    parsed = [_row(fields, i + 2, width) for i, fields in enumerate(csv.reader(lines[1:]))]
    rows = tuple(row[:4] for row in parsed)
    _check_evaluations(rows)
    return rows, tuple(row[4] for row in parsed)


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
    names = next(csv.reader(lines[:1]), [])
    extra = names[len(header) :]
    if tuple(names[: len(header)]) != header or (extra and (not more or extra[0] != more)):
        raise RunDirectoryError(f"{path.name} does not start with the header {','.join(header)}")
    if rows is not None and len(lines) - 1 != rows:
        raise RunDirectoryError(f"{path.name} has {len(lines) - 1} rows, not {rows}")
    columns = [names.index(name) for name in counts]
    for i, fields in enumerate(csv.reader(lines[1:])):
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
    rows, primitives = read_evaluation(path / "evaluation.csv")
    _check_final(rows, summary, config["run"])
    counts = ("episode", "policy_length", "mode", "failed")
    _check_table(path / "episodes.csv", EPISODE_COLUMNS, summary["episodes"], "goal", counts)
    lengths = ("episode", "goal_index", "length")
    _check_table(path / "chosen_lengths.csv", CHOSEN_LENGTH_COLUMNS, counts=lengths)
    digest = hashlib.sha256((path / "evaluation.csv").read_bytes()).hexdigest()
    return FinishedRun(path, config, summary, rows, fingerprint, digest, primitives)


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
    else the first). Per environment, the runs compared end at the same point: the most common
    final episode, or primitive budget for runs budgeted in primitives (whose final episodes
    differ); runs ending elsewhere are left out.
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
    final: dict[str, tuple[str, int]] = {}
    for env in dict.fromkeys(r.env for r in kept):
        counts = Counter(_end(r) for r in kept if r.env == env)
        final[env] = max(counts, key=lambda e: (counts[e], e[0] == "episodes", e[1]))
    comparable = [r for r in kept if _end(r) == final[r.env]]
    left += [
        (r.path, f"ends at {_said(_end(r))}; the other runs of {r.env} end at {_said(final[r.env])}")
        for r in kept
        if _end(r) != final[r.env]
    ]
    order = {id(r): i for i, r in enumerate(runs)}
    return sorted(comparable, key=lambda r: order[id(r)]), left
