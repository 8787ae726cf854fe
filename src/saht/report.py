"""Reports of a sweep: one tidy table of every run's evaluation, a comparison figure per
environment, and the final-error statistics with Welch's t-tests between learners.

``write_report(SWEEP_DIR)`` writes ``SWEEP_DIR/report/``:

- ``evaluation.parquet`` and ``evaluation.csv``: columns ``env, learner, seed, episode,
  subspace, mean_error, mean_raw_error``, one row per run × evaluation × outcome subspace;
- ``final_errors.csv`` (each run's error at its last evaluation) and ``welch.csv`` (the tests);
- ``ENV.png``: mean error per subspace vs episodes, one line per learner, the mean over seeds
  and its 95 % Student-t confidence interval (mean ± t₀.₉₇₅,ₙ₋₁ · sd / √n);
- ``behaviour.csv``: per env × learner × goal subspace, from the runs' ``episodes.csv``: the
  median policy length over all episodes of all seeds, and the share of episodes spent on teacher
  strategies in the first and in the last fifth of the runs (SGIM-PB's Fig. 7 and its
  "teachers are asked early" finding);
- ``report.md``: the final-error table (mean ± sd over seeds, n) per learner × subspace, the
  p-values of Welch's t-test (``scipy.stats.ttest_ind(equal_var=False)``) between learners, and
  the behaviour table.
"""

from __future__ import annotations

import itertools
import json
import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy import stats

from saht.errors import ConfigError

__all__ = [
    "TIDY_COLUMNS",
    "behaviour_summary",
    "confidence_band",
    "error_summary",
    "final_errors",
    "load_evaluations",
    "plot_environment",
    "welch_tests",
    "write_report",
]

TIDY_COLUMNS = ("env", "learner", "seed", "episode", "subspace", "mean_error", "mean_raw_error")
RUN_KEYS = ["env", "learner", "seed"]
BEHAVIOUR_COLUMNS = ["env", "learner", "goal_subspace", "median_length", "teacher_early",
                     "teacher_late", "episodes"]


def _finished_runs(sweep_dir: Path) -> tuple[list[Path], list[str]]:
    """Run directories with a summary.json, and a note for each other run directory."""
    runs_dir = Path(sweep_dir) / "runs"
    if not runs_dir.is_dir():
        raise ConfigError(f"{sweep_dir} is not a sweep directory: it has no runs/")
    finished, missing = [], []
    for run_dir in sorted(p for p in runs_dir.iterdir() if p.is_dir()):
        if (run_dir / "summary.json").is_file() and (run_dir / "evaluation.csv").is_file():
            finished.append(run_dir)
        else:
            missing.append(f"{run_dir.name}: {_why_missing(run_dir)}")
    return finished, missing


def _why_missing(run_dir: Path) -> str:
    try:
        error = json.loads((run_dir / "error.json").read_text())
        return f"failed: {error['type']}: {error['message']}".splitlines()[0]
    except (OSError, ValueError, KeyError, TypeError):
        return "not finished"


def _read_run(run_dir: Path) -> pd.DataFrame:
    """One run's evaluation.csv with its env, learner and seed (from config.json)."""
    try:
        run = json.loads((run_dir / "config.json").read_text())["run"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{run_dir} has no readable config.json: {err}") from None
    table = pd.read_csv(run_dir / "evaluation.csv", dtype={"subspace": str})
    return table.assign(env=run["env"], learner=run["learner"], seed=int(run["seed"]))


def load_evaluations(sweep_dir: str | Path) -> pd.DataFrame:
    """The tidy table of every finished run's evaluation (columns :data:`TIDY_COLUMNS`).

    Raises:
        ConfigError: ``sweep_dir`` has no ``runs/`` or no finished run.
    """
    finished, _ = _finished_runs(Path(sweep_dir))
    if not finished:
        raise ConfigError(f"{sweep_dir} has no finished run (no runs/*/summary.json)")
    table = pd.concat([_read_run(d) for d in finished], ignore_index=True)
    table = table[list(TIDY_COLUMNS)].astype(
        {"episode": "int64", "seed": "int64", "mean_error": "float64", "mean_raw_error": "float64"}
    )
    return table.sort_values([*RUN_KEYS, "episode"], kind="stable", ignore_index=True)


def final_errors(table: pd.DataFrame) -> pd.DataFrame:
    """Each run's errors at its last evaluation: one row per env × learner × seed × subspace."""
    last = table.groupby(RUN_KEYS)["episode"].transform("max")
    return table[table["episode"] == last].reset_index(drop=True)


def error_summary(final: pd.DataFrame) -> pd.DataFrame:
    """Mean, sample standard deviation (ddof 1) and number of seeds of the final error, per
    env × learner × subspace."""
    grouped = final.groupby(["env", "learner", "subspace"], sort=False)["mean_error"]
    return grouped.agg(mean="mean", sd=lambda v: v.std(ddof=1), n="count").reset_index()


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    if min(len(a), len(b)) < 2:
        return math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # identical samples: nan
        result = stats.ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def welch_tests(final: pd.DataFrame) -> pd.DataFrame:
    """Welch's t-test of the final error between every pair of learners, per env × subspace.

    Returns:
        Columns ``env, subspace, learner_a, learner_b, n_a, n_b, t, p`` (``nan`` where a learner
        has fewer than two seeds or both samples are constant).
    """
    rows = []
    for (env, subspace), group in final.groupby(["env", "subspace"], sort=False):
        samples = {k: g["mean_error"].to_numpy() for k, g in group.groupby("learner", sort=False)}
        for a, b in itertools.combinations(samples, 2):
            t, p = _welch(samples[a], samples[b])
            rows.append(
                {
                    "env": env,
                    "subspace": subspace,
                    "learner_a": a,
                    "learner_b": b,
                    "n_a": len(samples[a]),
                    "n_b": len(samples[b]),
                    "t": t,
                    "p": p,
                }
            )
    columns = ["env", "subspace", "learner_a", "learner_b", "n_a", "n_b", "t", "p"]
    return pd.DataFrame(rows, columns=columns)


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


def _draw_learner(ax: plt.Axes, rows: pd.DataFrame, learner: str) -> None:
    curves = rows.pivot_table(index="seed", columns="episode", values="mean_error")
    curves = curves.dropna(axis=1)  # episodes every seed reached
    mean, low, high = confidence_band(curves.to_numpy())
    (line,) = ax.plot(curves.columns, mean, label=f"{learner} (n={len(curves)})")
    ax.fill_between(curves.columns, low, high, color=line.get_color(), alpha=0.2, linewidth=0)


def plot_environment(table: pd.DataFrame, env: str, path: str | Path) -> Path:
    """Mean error per subspace vs episodes on ``env``: one line per learner, mean over seeds
    with its 95 % t-interval band."""
    rows = table[table["env"] == env]
    subspaces = list(dict.fromkeys(rows["subspace"]))
    fig, axes = _axes(len(subspaces))
    for ax, subspace in zip(axes, subspaces, strict=True):
        for learner, group in rows[rows["subspace"] == subspace].groupby("learner", sort=False):
            _draw_learner(ax, group, learner)
        ax.set_title(f"{env}: {subspace}")
        ax.set_xlabel("episodes")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean error (normalised)")
    axes[0].legend(fontsize=7, title="mean, 95 % t-interval", title_fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _read_episodes(run_dir: Path) -> pd.DataFrame | None:
    """One run's episodes.csv (goal subspace, strategy, length) with its env, learner and seed."""
    path = run_dir / "episodes.csv"
    if not path.is_file():
        return None
    episodes = pd.read_csv(path, dtype={"goal_subspace": str, "strategy": str})
    if not {"episode", "goal_subspace", "strategy", "policy_length"} <= set(episodes.columns):
        return None
    run = json.loads((run_dir / "config.json").read_text())["run"]
    episodes = episodes[["episode", "goal_subspace", "strategy", "policy_length"]]
    return episodes.assign(env=run["env"], learner=run["learner"], seed=int(run["seed"]))


def behaviour_summary(sweep_dir: str | Path, fraction: float = 0.2) -> pd.DataFrame:
    """What each learner did, from its runs' ``episodes.csv``: per env × learner × goal subspace,
    ``median_length`` (policy length over all episodes of all seeds) and ``teacher_early`` /
    ``teacher_late``, the share of episodes with a teacher strategy in the first and last
    ``fraction`` of each run. Empty when no run has per-episode records."""
    finished, _ = _finished_runs(Path(sweep_dir))
    parts = [t for t in (_read_episodes(d) for d in finished) if t is not None and len(t)]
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
    keys = ["env", "learner", "goal_subspace"]
    grouped = episodes.groupby(keys, sort=False)
    summary = grouped.agg(median_length=("policy_length", "median"), episodes=("episode", "size"))
    summary["teacher_early"] = episodes[episodes["early"]].groupby(keys, sort=False)["teacher"].mean()
    summary["teacher_late"] = episodes[episodes["late"]].groupby(keys, sort=False)["teacher"].mean()
    return summary.reset_index()[BEHAVIOUR_COLUMNS]


def _number(value: float, digits: int = 4) -> str:
    return "–" if value is None or math.isnan(value) else f"{value:.{digits}g}"


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: list[str], body: list[list[str]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)), *(_row(r) for r in body)]


def _summary_table(summary: pd.DataFrame, subspaces: list[str]) -> list[str]:
    cells = {
        (r.learner, r.subspace): f"{_number(r.mean)} ± {_number(r.sd)} (n={r.n})"
        for r in summary.itertuples()
    }
    learners = list(dict.fromkeys(summary["learner"]))
    body = [[lr, *(cells.get((lr, s), "–") for s in subspaces)] for lr in learners]
    return _table(["learner", *subspaces], body)


def _welch_table(tests: pd.DataFrame, subspaces: list[str]) -> list[str]:
    cells = {(r.learner_a, r.learner_b, r.subspace): _number(r.p, 3) for r in tests.itertuples()}
    pairs = list(dict.fromkeys(zip(tests["learner_a"], tests["learner_b"], strict=True)))
    body = [[f"{a} vs {b}", *(cells.get((a, b, s), "–") for s in subspaces)] for a, b in pairs]
    return _table(["learners", *subspaces], body)


def _behaviour_table(rows: pd.DataFrame) -> list[str]:
    body = [
        [r.learner, r.goal_subspace, _number(r.median_length, 3), _number(r.teacher_early, 2),
         _number(r.teacher_late, 2), str(r.episodes)]
        for r in rows.itertuples()
    ]
    header = ["learner", "goal subspace", "median policy length", "teachers, first fifth",
              "teachers, last fifth", "episodes"]
    return _table(header, body)


def _env_section(env: str, final: pd.DataFrame, behaviour: pd.DataFrame | None = None) -> list[str]:
    rows = final[final["env"] == env]
    subspaces = list(dict.fromkeys(rows["subspace"]))
    episodes = sorted(rows["episode"].unique())
    lines = [
        f"## {env}",
        "",
        f"![{env}]({env}.png)",
        "",
        f"### Final error (episode {', '.join(map(str, episodes))}): mean ± sd over seeds",
        "",
        *_summary_table(error_summary(rows), subspaces),
        "",
    ]
    tests = welch_tests(rows)
    if len(tests):
        lines += [
            "### Welch's t-test p-values between learners (final error)",
            "",
            *_welch_table(tests, subspaces),
            "",
        ]
    if behaviour is not None and len(behaviour[behaviour["env"] == env]):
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
    final: pd.DataFrame,
    missing: list[str],
    behaviour: pd.DataFrame | None = None,
) -> str:
    n_runs = len(final[RUN_KEYS].drop_duplicates())
    lines = [
        f"# Sweep report: {sweep_dir.resolve().name}",
        "",
        (
            f"{n_runs} finished runs; learners: {', '.join(dict.fromkeys(table['learner']))}. "
            "Errors are the normalised mean distances to the test goals (lower is better). "
            "Figures: mean over seeds with its 95 % Student-t confidence interval "
            "(mean ± t₀.₉₇₅,ₙ₋₁·sd/√n). Tables: final error, mean ± sample sd (ddof 1) over "
            "seeds; p-values of Welch's unequal-variance t-test "
            "(`scipy.stats.ttest_ind(equal_var=False)`), not corrected for multiple tests; "
            "– where the test is undefined (fewer than two seeds or constant samples)."
        ),
        "",
    ]
    for env in dict.fromkeys(table["env"]):
        lines += _env_section(env, final, behaviour)
    if missing:
        lines += ["## Runs not included", "", *(f"- {m}" for m in missing), ""]
    return "\n".join(lines)


def write_report(sweep_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write the tidy table, the figures and ``report.md`` of a sweep; return ``report.md``.

    Args:
        sweep_dir: the sweep directory (with ``runs/ENV__LEARNER__SEED/``).
        out: the report directory; ``SWEEP_DIR/report`` if None.

    Raises:
        ConfigError: ``sweep_dir`` is not a sweep directory or has no finished run.
    """
    sweep_dir = Path(sweep_dir)
    out = Path(out) if out is not None else sweep_dir / "report"
    table = load_evaluations(sweep_dir)
    _, missing = _finished_runs(sweep_dir)
    out.mkdir(parents=True, exist_ok=True)
    table.to_parquet(out / "evaluation.parquet", index=False)
    table.to_csv(out / "evaluation.csv", index=False)
    final = final_errors(table)
    final.to_csv(out / "final_errors.csv", index=False)
    welch_tests(final).to_csv(out / "welch.csv", index=False)
    for env in dict.fromkeys(table["env"]):
        plot_environment(table, env, out / f"{env}.png")
    behaviour = behaviour_summary(sweep_dir)
    behaviour.to_csv(out / "behaviour.csv", index=False)
    path = out / "report.md"
    path.write_text(_markdown(sweep_dir, table, final, missing, behaviour))
    return path
