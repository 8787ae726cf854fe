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

from saht.report.document import write_report
from saht.report.figures import plot_environment
from saht.report.statistics import confidence_band, error_summary, welch_tests
from saht.report.tables import (
    TIDY_COLUMNS,
    behaviour_summary,
    checked_runs,
    chosen_length_summary,
    errors_at,
    final_errors,
    load_chosen_lengths,
    load_evaluations,
    run_groups,
    run_means,
)
from saht.run_figures import plot_chosen_lengths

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
    "load_evaluations",
    "plot_chosen_lengths",
    "plot_environment",
    "run_groups",
    "run_means",
    "welch_tests",
    "write_report",
]
