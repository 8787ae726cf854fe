"""``report.md`` and the report directory: every table written as CSV (and the tidy table as
Parquet), the figures, and the Markdown page that shows them."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pandas as pd

from saht import rundir
from saht.errors import ConfigError
from saht.plots import BOOTSTRAP_RESAMPLES
from saht.report.figures import plot_environment
from saht.report.hierarchy import hierarchy_summary, hierarchy_table
from saht.report.statistics import error_summary, welch_tests
from saht.report.tables import (
    RUN_KEYS,
    _behaviour_of,
    _chosen_lengths_of,
    _evaluations,
    _runs,
    checked_runs,
    chosen_length_summary,
    errors_at,
    final_errors,
    run_means,
)
from saht.run_figures import plot_chosen_lengths

__all__ = ["write_report"]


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
    if "hierarchy" in tables:
        lines += hierarchy_table(tables["hierarchy"], env)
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
        "hierarchy": hierarchy_summary(runs),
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
    if len(tables["hierarchy"]):
        tables["hierarchy"].to_csv(out / "hierarchy.csv", index=False)
    for env in dict.fromkeys(table["env"]) if figures else ():
        plot_environment(table, env, _inside(out, f"{env}.png"))
    for env, group in lengths[["env", "group"]].drop_duplicates().itertuples(index=False) if figures else ():
        plot_chosen_lengths(lengths, env, group, _inside(out, _lengths_figure(env, group)))
    path = out / "report.md"
    path.write_text(_markdown(sweep_dir, table, tables, missing, figures))
    return path
