"""Reports of a sweep: one tidy table of every run's evaluation, a comparison figure per
environment, and the final-error statistics with Welch's t-tests between learners.

Runs are grouped by setup (:func:`run_groups`): environment and its configuration, learner and
its parameters, all but the seed; every table has a ``group`` column (the learner's name, with
the parameters that differ when one learner has several setups) and compares groups, never
averaging runs of different setups.

``write_report(SWEEP_DIR)`` writes ``SWEEP_DIR/report/``:

- ``evaluation.parquet`` and ``evaluation.csv``: columns ``env, learner, seed, episode,
  subspace, mean_error, mean_raw_error``, one row per run × evaluation × outcome subspace;
- ``final_errors.csv`` (each run's error at its last evaluation) and ``welch.csv`` (the tests);
- ``run_means.csv``: each run's *mean error over all evaluations* per test set, the area under
  its error curve divided by the curve's length (trapezoid rule over the evaluation episodes), in
  linear units (``mean_error``) and of log10 of the error (``mean_log10_error``), with Welch's
  tests between learners in ``welch_run_means.csv``: how fast a learner learned, not only where
  it ended (teachers *bootstrap* learning);
- ``errors_at.csv`` and ``welch_at.csv`` (with ``at=(1000, 5000)`` or ``saht report --at``): each
  run's error at those evaluation episodes, and the tests;
- ``chosen_lengths.csv``: per env × learner × seed × test set, from each run's
  ``chosen_lengths.csv``, the mean length of the policies chosen for the test goals at the end of
  the run and the share of each length (the paper's Fig. 7), and ``ENV__LEARNER__lengths.png``,
  a histogram of those lengths per test set;
- ``ENV.png``: mean error per subspace vs episodes, one line per group, the mean over seeds
  and its 95 % bootstrap interval (:func:`saht.plots.error_band`, clipped to [0, 1]; a log axis
  where errors span a decade);
- ``behaviour.csv``: per env × learner × goal subspace, from the runs' ``episodes.csv``: the
  median policy length over all episodes of all seeds, and the share of episodes spent on teacher
  strategies in the first and in the last fifth of the runs ("teachers are asked early"), with
  an ``(all)`` row per learner that pools every goal subspace;
- ``report.md``: the final-error table (mean ± sd over seeds, n) per learner × subspace, the
  p-values of Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``) between learners, and
  the behaviour table.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import stats

from saht import rundir
from saht.errors import ConfigError, SahtError
from saht.plots import BANDS, BOOTSTRAP_RESAMPLES, error_band, setup_labels, spans_decades
from saht.rundir import EVALUATION_COLUMNS

__all__ = [
    "TIDY_COLUMNS",
    "behaviour_summary",
    "checked_runs",
    "chosen_length_summary",
    "confidence_band",
    "error_summary",
    "errors_at",
    "final_errors",
    "load_chosen_lengths",
    "run_groups",
    "run_means",
    "load_evaluations",
    "plot_environment",
    "welch_tests",
    "write_report",
]

TIDY_COLUMNS = ("env", "learner", "seed", "episode", "subspace", "mean_error", "mean_raw_error", "group")
RUN_KEYS = ["env", "learner", "group", "seed"]
BEHAVIOUR_COLUMNS = [
    "env",
    "learner",
    "goal_subspace",
    "median_length",
    "teacher_early",
    "teacher_late",
    "episodes",
    "group",
]


def checked_runs(sweep_dir: str | Path) -> tuple[list[rundir.FinishedRun], list[str]]:
    """The sweep's runs that can be reported, and one line per other run directory with the
    reason it is left out.

    Every run is read through :func:`saht.rundir.read_finished_run` (finished, complete rows, the
    same run in config.json and summary.json, errors inside [0, 1]) and the finished ones through
    :func:`saht.rundir.comparable_runs` (one per run identity, the same final episode per
    environment): a damaged, copied or mismatched run is never used, always listed.

    Raises:
        ConfigError: ``sweep_dir`` has no ``runs/``.
    """
    runs_dir = Path(sweep_dir) / "runs"
    if not runs_dir.is_dir():
        raise ConfigError(f"{sweep_dir} is not a sweep directory: it has no runs/")
    finished, left_out = [], []
    for run_dir in sorted(p for p in runs_dir.iterdir() if p.is_dir()):
        try:
            finished.append(rundir.read_finished_run(run_dir))
        except SahtError as err:
            left_out.append(f"{run_dir.name}: {_why_left_out(run_dir, err)}")
    kept, others = rundir.comparable_runs(finished)
    left_out += [f"{path.name}: {reason}" for path, reason in others]
    return kept, left_out


def _why_left_out(run_dir: Path, err: SahtError) -> str:
    if (run_dir / "summary.json").is_file():
        return f"damaged: {err}"
    try:
        error = json.loads((run_dir / "error.json").read_text())
        return f"failed: {error['type']}: {error['message']}".splitlines()[0]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return "not finished"


def _runs(sweep_dir: str | Path) -> list[rundir.FinishedRun]:
    runs, left_out = checked_runs(sweep_dir)
    if not runs:
        more = f" (and {len(left_out) - 1} more)" if len(left_out) > 1 else ""
        why = f"; left out: {left_out[0]}{more}" if left_out else ""
        raise ConfigError(f"{sweep_dir} has no finished run to report{why}")
    return runs


def run_groups(runs: list[rundir.FinishedRun]) -> dict[Path, str]:
    """Each run's group (by its directory): runs of one environment share a group when they
    share its configuration, the learner and its parameters (all but the seed); the group is
    named by the learner, and by the parameters that differ when one learner has several setups
    (:func:`saht.plots.setup_labels`)."""
    groups: dict[Path, str] = {}
    for env in dict.fromkeys(r.env for r in runs):
        of_env = [r for r in runs if r.env == env]
        labels = setup_labels(of_env)
        groups.update({r.path: labels[r.setup] for r in of_env})
    return groups


def _evaluations(runs: list[rundir.FinishedRun]) -> pd.DataFrame:
    groups = run_groups(runs)
    parts = [
        pd.DataFrame(list(run.rows), columns=list(EVALUATION_COLUMNS)).assign(
            env=run.env, learner=run.learner, seed=run.seed, group=groups[run.path]
        )
        for run in runs
    ]
    table = pd.concat(parts, ignore_index=True)[list(TIDY_COLUMNS)].astype(
        {"episode": "int64", "seed": "int64", "mean_error": "float64", "mean_raw_error": "float64"}
    )
    return table.sort_values([*RUN_KEYS, "episode"], kind="stable", ignore_index=True)


def load_evaluations(sweep_dir: str | Path) -> pd.DataFrame:
    """The tidy table of every reportable run's evaluation (columns :data:`TIDY_COLUMNS`; see
    :func:`checked_runs`).

    Raises:
        ConfigError: ``sweep_dir`` has no ``runs/`` or no run that can be reported.
    """
    return _evaluations(_runs(sweep_dir))


def final_errors(table: pd.DataFrame) -> pd.DataFrame:
    """Each run's errors at its last evaluation: one row per env × learner × seed × subspace."""
    last = table.groupby(RUN_KEYS)["episode"].transform("max")
    return table[table["episode"] == last].reset_index(drop=True)


def run_means(table: pd.DataFrame) -> pd.DataFrame:
    """Each run's mean error over all its evaluations, per test set: the area under the error
    curve (trapezoid rule over the evaluation episodes) divided by the curve's length.

    Returns:
        Columns ``env, learner, seed, subspace, first_episode, last_episode, mean_error,
        mean_log10_error`` (the same mean of log10 of the error, errors floored at 1e-12); a run
        with one evaluation gets that evaluation's value.
    """
    rows = []
    for (env, learner, group, seed, subspace), run in table.groupby([*RUN_KEYS, "subspace"], sort=False):
        run = run.sort_values("episode")
        x = run["episode"].to_numpy(dtype=float)
        y = run["mean_error"].to_numpy(dtype=float)
        rows.append(
            {
                "env": env,
                "learner": learner,
                "group": group,
                "seed": seed,
                "subspace": subspace,
                "first_episode": int(x[0]),
                "last_episode": int(x[-1]),
                "mean_error": _curve_mean(x, y),
                "mean_log10_error": _curve_mean(x, np.log10(np.maximum(y, 1e-12))),
            }
        )
    columns = [*RUN_KEYS, "subspace", "first_episode", "last_episode", "mean_error", "mean_log10_error"]
    return pd.DataFrame(rows, columns=columns)


def _curve_mean(x: np.ndarray, y: np.ndarray) -> float:
    if len(x) < 2 or x[-1] == x[0]:
        return float(y.mean())
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))


def errors_at(table: pd.DataFrame, episodes: list[int]) -> pd.DataFrame:
    """Each run's error per test set at the given evaluation episodes (runs without an
    evaluation at an episode are left out at that episode)."""
    return table[table["episode"].isin(list(episodes))].reset_index(drop=True)


def error_summary(final: pd.DataFrame, value: str = "mean_error", by: str | None = None) -> pd.DataFrame:
    """Mean, sample standard deviation (ddof 1) and number of seeds of ``value`` (default: the
    final error), per env × group (learner and its parameters) × subspace (× ``by``, e.g.
    ``"episode"``)."""
    keys = ["env", "learner", "group", "subspace", *([by] if by else [])]
    grouped = final.groupby(keys, sort=False)[value]
    return grouped.agg(mean="mean", sd=lambda v: v.std(ddof=1), n="count").reset_index()


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    if min(len(a), len(b)) < 2:
        return math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # identical samples: nan
        result = stats.ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def welch_tests(final: pd.DataFrame, value: str = "mean_error", by: str | None = None) -> pd.DataFrame:
    """Welch's t-test of ``value`` (default: the final error) between every pair of groups
    (learners, or one learner's setups: see :func:`run_groups`), per env × subspace (× ``by``,
    e.g. ``"episode"``).

    Returns:
        Columns ``env, subspace, [by,] learner_a, learner_b, n_a, n_b, t, p``, the groups in
        ``learner_a``/``learner_b`` (``nan`` where a group has fewer than two seeds or both
        samples are constant); ``t < 0`` when ``learner_a``'s values are lower.
    """
    keys = ["env", "subspace", *([by] if by else [])]
    rows = []
    for group_key, group in final.groupby(keys, sort=False):
        samples = {k: g[value].to_numpy() for k, g in group.groupby("group", sort=False)}
        for a, b in itertools.combinations(samples, 2):
            t, p = _welch(samples[a], samples[b])
            rows.append(
                {
                    **dict(zip(keys, group_key, strict=True)),
                    "learner_a": a,
                    "learner_b": b,
                    "n_a": len(samples[a]),
                    "n_b": len(samples[b]),
                    "t": t,
                    "p": p,
                }
            )
    return pd.DataFrame(rows, columns=[*keys, "learner_a", "learner_b", "n_a", "n_b", "t", "p"])


def confidence_band(values: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (rows) and its Student-t confidence interval, per column.

    Returns:
        ``(mean, low, high)``; ``low == high == mean`` with a single seed.
    """
    values = np.asarray(values, dtype=float)
    mean = values.mean(axis=0)
    n = values.shape[0]
    if n < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + level / 2, n - 1) * values.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


def _axes(n: int) -> tuple[plt.Figure, list[plt.Axes]]:
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.3 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, list(axes.ravel()[:n])


def _draw_learner(ax: plt.Axes, rows: pd.DataFrame, learner: str, band: str = "ci") -> np.ndarray:
    curves = rows.pivot_table(index="seed", columns="episode", values="mean_error")
    curves = curves.dropna(axis=1)  # episodes every seed reached
    mean, low, high = error_band(curves.to_numpy(), band)
    (line,) = ax.plot(curves.columns, mean, label=f"{learner} (n={len(curves)})")
    if band != "none" and len(curves) > 1:
        ax.fill_between(curves.columns, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
    return curves.to_numpy().ravel()


def plot_environment(table: pd.DataFrame, env: str, path: str | Path, band: str = "ci") -> Path:
    """Mean error per subspace vs episodes on ``env``: one line per group (learner and its
    parameters, :func:`run_groups`), mean over seeds with the ``band`` of
    :func:`saht.plots.error_band` (default its 95 % bootstrap interval of the mean, clipped to
    [0, 1]); a logarithmic error axis where a subspace's errors span a decade or more."""
    rows = table[table["env"] == env]
    subspaces = list(dict.fromkeys(rows["subspace"]))
    fig, axes = _axes(len(subspaces))
    for ax, subspace in zip(axes, subspaces, strict=True):
        drawn = [
            _draw_learner(ax, group, name, band)
            for name, group in rows[rows["subspace"] == subspace].groupby("group", sort=False)
        ]
        ax.set_title(f"{env}: {subspace}")
        ax.set_xlabel("episodes")
        if drawn and spans_decades(np.concatenate(drawn)):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean error (normalised)")
    axes[0].legend(fontsize=7, title=BANDS[band], title_fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _read_episodes(run: rundir.FinishedRun) -> pd.DataFrame | None:
    """One run's episodes.csv (goal subspace, strategy, length) with its env, learner and seed
    (None if the run has none; read_finished_run has checked it is complete)."""
    path = run.path / "episodes.csv"
    if not path.is_file():
        return None
    columns = ["episode", "goal_subspace", "strategy", "policy_length"]
    episodes = pd.read_csv(path, usecols=columns, dtype={"goal_subspace": str, "strategy": str})
    return episodes.assign(env=run.env, learner=run.learner, seed=run.seed)


def _with_groups(parts: list[tuple[rundir.FinishedRun, pd.DataFrame]], runs) -> list[pd.DataFrame]:
    groups = run_groups(runs)
    return [table.assign(group=groups[run.path]) for run, table in parts]


def behaviour_summary(sweep_dir: str | Path, fraction: float = 0.2) -> pd.DataFrame:
    """What each learner did, from its runs' ``episodes.csv``: per env × learner × goal subspace,
    ``median_length`` (policy length over all episodes of all seeds) and ``teacher_early`` /
    ``teacher_late``, the share of episodes with a teacher strategy in the first and last
    ``fraction`` of each run. Empty when no run has per-episode records."""
    return _behaviour_of(_runs(sweep_dir), fraction)


def _behaviour_of(runs: list[rundir.FinishedRun], fraction: float = 0.2) -> pd.DataFrame:
    read = [(run, _read_episodes(run)) for run in runs]
    parts = _with_groups([(r, t) for r, t in read if t is not None and len(t)], runs)
    if not parts:
        return pd.DataFrame(columns=BEHAVIOUR_COLUMNS)
    episodes = pd.concat(parts, ignore_index=True).dropna(subset=["goal_subspace"])
    last = episodes.groupby(RUN_KEYS)["episode"].transform("max") + 1
    teacher = episodes["strategy"].str.contains("teacher", na=False)
    episodes = episodes.assign(
        teacher=teacher,
        early=episodes["episode"] < fraction * last,
        late=episodes["episode"] >= (1 - fraction) * last,
    )
    pooled = episodes.assign(goal_subspace="(all)")
    return pd.concat([_behaviour(episodes), _behaviour(pooled)], ignore_index=True).sort_values(
        ["env", "learner"], kind="stable", ignore_index=True
    )


def _behaviour(episodes: pd.DataFrame) -> pd.DataFrame:
    keys = ["env", "learner", "group", "goal_subspace"]
    grouped = episodes.groupby(keys, sort=False)
    summary = grouped.agg(median_length=("policy_length", "median"), episodes=("episode", "size"))
    summary["teacher_early"] = episodes[episodes["early"]].groupby(keys, sort=False)["teacher"].mean()
    summary["teacher_late"] = episodes[episodes["late"]].groupby(keys, sort=False)["teacher"].mean()
    return summary.reset_index()[BEHAVIOUR_COLUMNS]


LENGTH_COLUMNS = [
    "env",
    "learner",
    "seed",
    "test_set",
    "goals",
    "mean_length",
    "median_length",
    "share_length_1",
    "share_none",
    "group",
]


def load_chosen_lengths(sweep_dir: str | Path) -> pd.DataFrame:
    """Every finished run's ``chosen_lengths.csv`` (policy length chosen for each test goal at
    the end of the run) with its env, learner and seed; empty if no run has one."""
    return _chosen_lengths_of(_runs(sweep_dir))


def _chosen_lengths_of(runs: list[rundir.FinishedRun]) -> pd.DataFrame:
    parts = []
    for run in runs:
        path = run.path / "chosen_lengths.csv"
        if path.is_file():
            lengths = pd.read_csv(path, dtype={"test_set": str, "subspace": str})
            parts.append((run, lengths.assign(env=run.env, learner=run.learner, seed=run.seed)))
    parts = _with_groups(parts, runs)
    columns = [*RUN_KEYS, "episode", "test_set", "subspace", "goal_index", "length"]
    if not parts:
        return pd.DataFrame(columns=columns)
    return pd.concat(parts, ignore_index=True)[columns]


def chosen_length_summary(lengths: pd.DataFrame) -> pd.DataFrame:
    """Per env × learner × seed × test set: mean and median chosen length, the share of
    length-1 policies and of goals with no policy (length 0). Columns :data:`LENGTH_COLUMNS`."""
    if not len(lengths):
        return pd.DataFrame(columns=LENGTH_COLUMNS)
    grouped = lengths.assign(one=lengths["length"] == 1, none=lengths["length"] == 0).groupby(
        [*RUN_KEYS, "test_set"], sort=False
    )
    summary = grouped.agg(
        goals=("length", "size"),
        mean_length=("length", "mean"),
        median_length=("length", "median"),
        share_length_1=("one", "mean"),
        share_none=("none", "mean"),
    )
    return summary.reset_index()[LENGTH_COLUMNS]


def plot_chosen_lengths(lengths: pd.DataFrame, env: str, learner: str, path: str | Path) -> Path:
    """Histogram of the policy lengths ``learner`` (a group when ``lengths`` has a ``group``
    column, see :func:`run_groups`) chose for each test set's goals at the end of its runs on
    ``env`` (all seeds pooled; share of goals per length, 0 = no policy)."""
    column = "group" if "group" in lengths.columns else "learner"
    rows = lengths[(lengths["env"] == env) & (lengths[column] == learner)]
    test_sets = list(dict.fromkeys(rows["test_set"]))
    top = int(rows["length"].max()) if len(rows) else 1
    fig, ax = plt.subplots(figsize=(min(10.0, 2.5 + 0.8 * (top + 1)), 3.6))
    width = 0.8 / max(1, len(test_sets))
    for k, name in enumerate(test_sets):
        counts = np.bincount(rows.loc[rows["test_set"] == name, "length"].to_numpy(int), minlength=top + 1)
        ax.bar(
            np.arange(top + 1) + (k - (len(test_sets) - 1) / 2) * width,
            counts / counts.sum(),
            width,
            label=name,
        )
    n = rows["seed"].nunique()
    ax.set_xticks(range(top + 1), ["none", *map(str, range(1, top + 1))])
    ax.set_xlabel("length of the chosen policy (primitives)")
    ax.set_ylabel("share of test goals")
    ax.set_title(f"{env}: {learner}, policies chosen for the test goals (n={n} seeds)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _number(value: float, digits: int = 4) -> str:
    return "–" if value is None or math.isnan(value) else f"{value:.{digits}g}"


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: list[str], body: list[list[str]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)), *(_row(r) for r in body)]


def _summary_table(summary: pd.DataFrame, subspaces: list[str]) -> list[str]:
    cells = {
        (r.group, r.subspace): f"{_number(r.mean)} ± {_number(r.sd)} (n={r.n})" for r in summary.itertuples()
    }
    learners = list(dict.fromkeys(summary["group"]))
    body = [[lr, *(cells.get((lr, s), "–") for s in subspaces)] for lr in learners]
    return _table(["learner", *subspaces], body)


def _welch_table(tests: pd.DataFrame, subspaces: list[str]) -> list[str]:
    cells = {(r.learner_a, r.learner_b, r.subspace): _number(r.p, 3) for r in tests.itertuples()}
    pairs = list(dict.fromkeys(zip(tests["learner_a"], tests["learner_b"], strict=True)))
    body = [[f"{a} vs {b}", *(cells.get((a, b, s), "–") for s in subspaces)] for a, b in pairs]
    return _table(["learners", *subspaces], body)


def _behaviour_table(rows: pd.DataFrame) -> list[str]:
    body = [
        [
            r.group,
            r.goal_subspace,
            _number(r.median_length, 3),
            _number(r.teacher_early, 2),
            _number(r.teacher_late, 2),
            str(r.episodes),
        ]
        for r in rows.itertuples()
    ]
    header = [
        "learner",
        "goal subspace",
        "median policy length",
        "teachers, first fifth",
        "teachers, last fifth",
        "episodes",
    ]
    return _table(header, body)


def _value_tables(
    title: str, rows: pd.DataFrame, value: str, subspaces: list[str], by: str | None = None
) -> list[str]:
    """A mean ± sd table of ``value`` and its Welch p-values (per ``by`` value, if given)."""
    lines: list[str] = []
    for key, part in rows.groupby(by, sort=True) if by else [(None, rows)]:
        heading = f"{title} {key}" if by else title
        lines += [
            f"### {heading}: mean ± sd over seeds",
            "",
            *_summary_table(error_summary(part, value), subspaces),
            "",
        ]
        tests = welch_tests(part, value)
        if len(tests):
            lines += [
                f"### Welch's t-test p-values between learners ({heading.lower()})",
                "",
                *_welch_table(tests, subspaces),
                "",
            ]
    return lines


def _length_table(summary: pd.DataFrame) -> list[str]:
    body = []
    for (learner, test_set), g in summary.groupby(["group", "test_set"], sort=False):
        sd = g["mean_length"].std(ddof=1) if len(g) > 1 else math.nan
        body.append(
            [
                learner,
                test_set,
                f"{_number(g['mean_length'].mean(), 3)} ± {_number(sd, 2)}",
                _number(g["median_length"].median(), 3),
                _number(g["share_length_1"].mean(), 2),
                _number(g["share_none"].mean(), 2),
                str(len(g)),
            ]
        )
    header = [
        "learner",
        "test set",
        "mean chosen length (± sd over seeds)",
        "median of seeds' medians",
        "share length 1",
        "share none",
        "seeds",
    ]
    return _table(header, body)


def _env_section(env: str, tables: dict[str, pd.DataFrame], figures: bool = True) -> list[str]:
    final = tables["final"][tables["final"]["env"] == env]
    subspaces = list(dict.fromkeys(final["subspace"]))
    episodes = sorted(final["episode"].unique())
    lines = [f"## {env}", "", *([f"![{env}]({env}.png)", ""] if figures else [])]
    lines += _value_tables(
        f"Final error (episode {', '.join(map(str, episodes))})", final, "mean_error", subspaces
    )
    means = tables["run_means"][tables["run_means"]["env"] == env]
    lines += _value_tables(
        "Mean error over all evaluations (area under the curve ÷ its length)", means, "mean_error", subspaces
    )
    lines += _value_tables("Mean log10 error over all evaluations", means, "mean_log10_error", subspaces)
    at = tables["at"][tables["at"]["env"] == env]
    if len(at):
        lines += _value_tables("Error at episode", at, "mean_error", subspaces, by="episode")
    lengths = tables["lengths"][tables["lengths"]["env"] == env]
    if len(lengths):
        lines += [
            "### Policy lengths chosen for the test goals at the end of the runs (Fig. 7)",
            "",
            *_length_table(lengths),
            "",
            *(
                f"![{lr} lengths]({_lengths_figure(env, lr)})"
                for lr in (dict.fromkeys(lengths["group"]) if figures else ())
            ),
            "",
        ]
    behaviour = tables["behaviour"]
    if len(behaviour[behaviour["env"] == env]):
        lines += [
            "### Behaviour (all seeds' episodes.csv): policy length and teacher use per goal subspace",
            "",
            *_behaviour_table(behaviour[behaviour["env"] == env]),
            "",
        ]
    return lines


def _markdown(
    sweep_dir: Path,
    table: pd.DataFrame,
    tables: dict[str, pd.DataFrame],
    missing: list[str],
    figures: bool = True,
) -> str:
    final = tables["final"]
    n_runs = len(final[RUN_KEYS].drop_duplicates())
    lines = [
        f"# Sweep report: {sweep_dir.resolve().name}",
        "",
        (
            f"{n_runs} finished runs; learners: {', '.join(dict.fromkeys(table['group']))}. "
            "Runs are averaged only within one setup (environment and its configuration, learner "
            "and its parameters); a learner with several setups is named with the parameters "
            "that differ. "
            "Errors are the normalised mean distances to the test goals (lower is better). "
            "Figures: mean over seeds with the 95 % bootstrap interval of the mean "
            f"({BOOTSTRAP_RESAMPLES} resamples of the seeds, percentiles 2.5-97.5, clipped to "
            "[0, 1]); a logarithmic error axis where errors span a decade. "
            "Tables: mean ± sample sd (ddof 1) over "
            "seeds; p-values of Welch's unequal-variance t-test "
            "(`scipy.stats.ttest_ind(equal_var=False)`), not corrected for multiple tests; "
            "– where the test is undefined (fewer than two seeds or constant samples). "
            "The mean error over all evaluations is each run's area under its error curve "
            "(trapezoid rule) divided by the curve's length in episodes."
        ),
        "",
    ]
    for env in dict.fromkeys(table["env"]):
        lines += _env_section(env, tables, figures)
    if missing:
        lines += [
            "## Runs left out",
            "",
            "Not used in any table or figure above (unfinished, failed, damaged, a copy of another "
            "run, or ending at another episode than the other runs of its environment):",
            "",
            *(f"- {m}" for m in missing),
            "",
        ]
    return "\n".join(lines)


def write_report(
    sweep_dir: str | Path, out: str | Path | None = None, at: tuple[int, ...] = (), figures: bool = True
) -> Path:
    """Write the tidy table, the figures and ``report.md`` of a sweep; return ``report.md``.

    Args:
        sweep_dir: the sweep directory (with ``runs/ENV__LEARNER__SEED/``).
        out: the report directory; ``SWEEP_DIR/report`` if None.
        at: evaluation episodes at which to compare the learners too (e.g. ``(1000, 5000)``).
        figures: draw the figures (without, only the tables and ``report.md``: faster).

    Every run is checked first (:func:`checked_runs`); those left out are listed with their
    reason in ``report.md``. Nothing is written outside ``out``, whatever a run's files say.

    Raises:
        ConfigError: ``sweep_dir`` is not a sweep directory or has no run that can be reported.
        RunDirectoryError: ``out`` cannot be written.
    """
    sweep_dir = Path(sweep_dir)
    out = Path(out) if out is not None else sweep_dir / "report"
    runs, missing = checked_runs(sweep_dir)
    if not runs:
        _runs(sweep_dir)  # raises, naming what was left out
    rundir.check_output_path(out)
    try:
        return _write(sweep_dir, out, runs, missing, at, figures)
    except OSError as err:
        raise rundir.system_error(err, "write the report") from err


def _lengths_figure(env: str, group: str) -> str:
    """``ENV__GROUP__lengths.png``, the group's spaces and signs made file-name safe."""
    return f"{env}__{re.sub(r'[^A-Za-z0-9_.:+-]+', '_', group)}__lengths.png"


def _inside(out: Path, name: str) -> Path:
    """``out / name``, refusing any name that is not a plain file name inside ``out``."""
    path = out / name
    if not rundir.safe_name(name) or path.resolve().parent != out.resolve():
        raise ConfigError(f"refusing to write {name!r}: not a plain file name inside {out}")
    return path


def _write(sweep_dir: Path, out: Path, runs, missing: list[str], at: tuple[int, ...], figures: bool) -> Path:
    table = _evaluations(runs)
    out.mkdir(parents=True, exist_ok=True)
    table.to_parquet(out / "evaluation.parquet", index=False)
    table.to_csv(out / "evaluation.csv", index=False)
    lengths = _chosen_lengths_of(runs)
    tables = {
        "final": final_errors(table),
        "run_means": run_means(table),
        "at": errors_at(table, list(at)),
        "lengths": chosen_length_summary(lengths),
        "behaviour": _behaviour_of(runs),
    }
    tables["final"].to_csv(out / "final_errors.csv", index=False)
    welch_tests(tables["final"]).to_csv(out / "welch.csv", index=False)
    tables["run_means"].to_csv(out / "run_means.csv", index=False)
    pd.concat(
        [welch_tests(tables["run_means"], v).assign(value=v) for v in ("mean_error", "mean_log10_error")],
        ignore_index=True,
    ).to_csv(out / "welch_run_means.csv", index=False)
    if at:
        tables["at"].to_csv(out / "errors_at.csv", index=False)
        welch_tests(tables["at"], by="episode").to_csv(out / "welch_at.csv", index=False)
    tables["lengths"].to_csv(out / "chosen_lengths.csv", index=False)
    tables["behaviour"].to_csv(out / "behaviour.csv", index=False)
    for env in dict.fromkeys(table["env"]) if figures else ():
        plot_environment(table, env, _inside(out, f"{env}.png"))
    for env, group in lengths[["env", "group"]].drop_duplicates().itertuples(index=False) if figures else ():
        plot_chosen_lengths(lengths, env, group, _inside(out, _lengths_figure(env, group)))
    path = out / "report.md"
    path.write_text(_markdown(sweep_dir, table, tables, missing, figures))
    return path
