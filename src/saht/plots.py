"""Figures of runs (docs/algorithms.md §8): error curves with seed bands, strategy and policy-length choice,
the procedure-use matrix (the discovered hierarchy)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backend_bases import FigureCanvasBase

from saht import rundir
from saht.errors import ConfigError, SahtError

__all__ = [
    "BANDS",
    "error_band",
    "group_runs",
    "setup_labels",
    "spans_decades",
    "write_run_figures",
    "plot_runs",
    "read_evaluation",
    "figure_path",
    "save_figure",
    "plot_strategy_choice",
    "plot_policy_lengths",
    "plot_procedure_matrix",
]


def read_evaluation(run_dir: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """evaluation.csv of a run, every row checked (:func:`saht.rundir.read_evaluation_rows`):
    test set → (episodes, mean errors).

    Raises:
        ConfigError: the run has no evaluation.csv, or a damaged one (naming the line).
    """
    path = Path(run_dir) / "evaluation.csv"
    if not path.is_file():
        raise ConfigError(f"{run_dir} is not a run directory: it has no evaluation.csv")
    try:
        rows = rundir.read_evaluation_rows(path)
    except SahtError as err:
        raise ConfigError(f"{run_dir}: {err}") from None
    return _curves(rows)


def _curves(rows) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    curves: dict[str, list[tuple[int, float]]] = defaultdict(list)
    for episode, test_set, error, _ in rows:
        curves[test_set].append((episode, error))
    return {k: (np.array([e for e, _ in v]), np.array([m for _, m in v])) for k, v in curves.items()}


def _grid(n: int) -> tuple[plt.Figure, np.ndarray]:
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, axes.ravel()


def plot_evaluation(results, path: Path, title: str) -> None:
    """Mean error per test set vs episodes for one run."""
    curves: dict[str, list[tuple[int, float]]] = defaultdict(list)
    for r in results:
        curves[r.test_set].append((r.episode, r.mean_error))
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, points in curves.items():
        ax.plot([e for e, _ in points], [m for _, m in points], marker=".", label=name)
    ax.set_xlabel("episodes")
    ax.set_ylabel("mean error (normalised)")
    if spans_decades(np.array([r.mean_error for r in results])):
        ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_strategy_choice(learner, path: Path, bins: int = 20) -> None:
    """Share of each strategy over time, per goal subspace (which strategy for which task)."""
    log = learner.log
    sub, strat = log.goal_subspace.data, log.strategy.data
    names = [n for i, n in enumerate(log.subspaces) if np.any(sub == i)]
    if not names:
        return
    edges = np.linspace(0, len(strat), bins + 1).astype(int)
    fig, axes = _grid(len(names))
    for ax, name in zip(axes, names, strict=False):
        mask = sub == log.subspaces.index(name)
        centres, shares = [], []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            window = strat[lo:hi][mask[lo:hi]]
            counts = np.bincount(window, minlength=len(log.strategies))
            shares.append(counts / max(1, counts.sum()))
            centres.append((lo + hi) / 2)
        shares_arr = np.array(shares)
        ax.stackplot(centres, shares_arr.T, labels=log.strategies)
        ax.set_title(f"goals in {name}")
        ax.set_xlabel("episodes")
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("strategy share")
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_policy_lengths(learner, path: Path) -> None:
    """Histogram of the policy length chosen per goal subspace (the paper's Fig. 7)."""
    log = learner.log
    sub, length = log.goal_subspace.data, log.policy_length.data
    names = [n for i, n in enumerate(log.subspaces) if np.any(sub == i)]
    if not names:
        return
    n_max = int(length.max()) if len(length) else 1
    fig, axes = _grid(len(names))
    for ax, name in zip(axes, names, strict=False):
        lengths = length[sub == log.subspaces.index(name)]
        counts = np.bincount(lengths, minlength=n_max + 1)[1:]
        ax.bar(np.arange(1, n_max + 1), counts / max(1, counts.sum()))
        ax.set_title(f"{name} (median {int(np.median(lengths))})")
        ax.set_xlabel("policy length")
        ax.set_xticks(np.arange(1, n_max + 1))
    axes[0].set_ylabel("share of episodes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def procedure_matrix(learner) -> tuple[list[str], list[str], np.ndarray]:
    """Counts of procedure types (rows, e.g. ``object1+object2``) used per goal subspace (columns)."""
    log = learner.log
    proc, sub = log.procedure.data, log.goal_subspace.data
    counts = np.zeros((len(log.procedures), len(log.subspaces)), dtype=int)
    used = (proc >= 0) & (sub >= 0)
    np.add.at(counts, (proc[used], sub[used]), 1)
    return list(log.procedures), list(log.subspaces), counts


def plot_procedure_matrix(learner, path: Path) -> None:
    """The procedure-use matrix: which subspace pairs are used to reach which subspace."""
    rows, cols, counts = procedure_matrix(learner)
    if not rows:
        return
    share = counts / np.maximum(1, counts.sum(axis=0, keepdims=True))
    fig, ax = plt.subplots(figsize=(1.2 * len(cols) + 2, 0.35 * len(rows) + 1.5))
    image = ax.imshow(share, cmap="viridis", aspect="auto", vmin=0, vmax=max(1e-9, share.max()))
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_xlabel("goal subspace")
    ax.set_ylabel("procedure")
    fig.colorbar(image, ax=ax, label="share of the subspace's procedures")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_run_figures(run_dir: Path, learner, results, env_name: str | None = None) -> None:
    """All figures of one run into ``run_dir/figures``, titled with the environment's registered
    name ``env_name`` (its class name if None)."""
    figures = Path(run_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    plot_evaluation(
        results,
        figures / "evaluation.png",
        f"{learner.name} on {env_name or type(learner.env).__name__}, seed {learner.seed}",
    )
    if len(learner.log.strategies) > 1:
        plot_strategy_choice(learner, figures / "strategies.png")
    if learner.params.max_policy_length > 1:
        plot_policy_lengths(learner, figures / "policy_lengths.png")
    plot_procedure_matrix(learner, figures / "procedures.png")
    extra = getattr(learner, "write_figures", None)
    if extra is not None:
        extra(figures)


def _finished_runs(run_dirs: list[Path]) -> list[rundir.FinishedRun]:
    """The finished runs to plot, each checked, one per run identity.

    Raises:
        ConfigError: naming the first run that is missing, damaged or a copy of another.
    """
    runs = []
    for run_dir in run_dirs:
        try:
            runs.append(rundir.read_finished_run(Path(run_dir)))
        except SahtError as err:
            raise ConfigError(f"{run_dir}: {err}") from None
    _, left_out = rundir.comparable_runs(runs)
    for path, reason in left_out:
        if reason.startswith("a copy"):
            raise ConfigError(f"{path}: {reason}; plot runs that can be compared")
    return runs


#: What ``band`` may be in :func:`plot_runs` and ``saht report``: its legend title.
BANDS = {
    "ci": "mean, 95 % bootstrap CI of the mean",
    "minmax": "mean, min-max over seeds",
    "sd": "mean ± sd over seeds",
    "none": "mean over seeds",
}

#: Resamples of the bootstrap interval (seeded: a figure is the same every time).
BOOTSTRAP_RESAMPLES = 2000


def error_band(values: np.ndarray, band: str = "ci") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (rows) of errors in [0, 1] and the band around it, per column.

    ``ci``: the percentile 2.5-97.5 interval of the mean over :data:`BOOTSTRAP_RESAMPLES`
    resamples of the seeds (fixed seed 0); ``minmax``: the seeds' range; ``sd``: mean ± sample sd;
    ``none``: the mean. Every band is clipped to [0, 1], the error's range; with one seed the
    band is the mean.

    Returns:
        ``(mean, low, high)``.

    Raises:
        ConfigError: an unknown ``band``.
    """
    if band not in BANDS:
        raise ConfigError(f"band must be one of {', '.join(BANDS)}, got {band!r}")
    values = np.asarray(values, dtype=float)
    mean = values.mean(axis=0)
    n = values.shape[0]
    if n < 2 or band == "none":
        return mean, mean, mean
    if band == "minmax":
        low, high = values.min(axis=0), values.max(axis=0)
    elif band == "sd":
        sd = values.std(axis=0, ddof=1)
        low, high = mean - sd, mean + sd
    else:
        rng = np.random.default_rng(0)
        picks = rng.integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))
        means = values[picks].mean(axis=1)
        low, high = np.percentile(means, [2.5, 97.5], axis=0)
    return mean, np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)


def _plain(text: str) -> dict:
    return json.loads(text) if text else {}


def setup_labels(runs: list[rundir.FinishedRun]) -> dict[tuple, str]:
    """A label per setup (:attr:`~saht.rundir.FinishedRun.setup`) of ``runs``: the learner, the
    environment when there are several, and the parameters whose values differ between setups
    (``sagg-riac gamma=2``); the learner's name alone when nothing else differs."""
    setups = list(dict.fromkeys(r.setup for r in runs))
    envs = {s[0] for s in setups}
    params = {s: (_plain(s[1]), _plain(s[3])) for s in setups}
    differing: list[tuple[int, str]] = []
    for i in (0, 1):
        keys = sorted({k for p in params.values() for k in p[i]})
        for key in keys:
            values = {json.dumps(p[i].get(key), sort_keys=True) for p in params.values()}
            if len(values) > 1:
                differing.append((i, key))
    labels = {}
    for s in setups:
        parts = [s[2], *([f"on {s[0]}"] if len(envs) > 1 else [])]
        parts += [f"{key}={_short(params[s][i].get(key))}" for i, key in differing]
        labels[s] = " ".join(parts)
    return labels


def _short(value) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def group_runs(runs: list[rundir.FinishedRun]) -> dict[str, list[rundir.FinishedRun]]:
    """The runs by setup (all but the seed the same), keyed by :func:`setup_labels`."""
    labels = setup_labels(runs)
    groups: dict[str, list[rundir.FinishedRun]] = defaultdict(list)
    for run in runs:
        groups[labels[run.setup]].append(run)
    return dict(groups)


def _shared_episodes(label: str, runs: list[rundir.FinishedRun]) -> None:
    """Refuse, in one line, runs of one setup that were not evaluated at the same episodes."""
    first = runs[0]
    episodes = tuple(dict.fromkeys(row[0] for row in first.rows))
    for run in runs[1:]:
        if tuple(dict.fromkeys(row[0] for row in run.rows)) != episodes:
            why = (
                f"end at different episodes ({first.final_episode} and {run.final_episode})"
                if run.final_episode != first.final_episode
                else "were evaluated at different episodes (another --eval-every)"
            )
            raise ConfigError(
                f"{first.path} and {run.path} are runs of one setup ({label}) but {why}; plot them separately"
            )


def spans_decades(values: np.ndarray) -> bool:
    """Whether positive errors span a factor of 10 or more (then a log axis reads better)."""
    values = np.asarray(values, dtype=float)
    positive = values[values > 0]
    return len(positive) > 1 and positive.max() >= 10 * positive.min()


#: The figure formats ``saht plot --out`` writes (by file suffix); others are refused.
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff")


def figure_path(out: Path) -> Path:
    """``out``, if matplotlib can write its format (named by its suffix)."""
    out = Path(out)
    formats = [f for f in FIGURE_FORMATS if f in FigureCanvasBase.get_supported_filetypes()]
    if out.suffix[1:].lower() not in formats:
        raise ConfigError(f"--out {out}: the figure format must be one of {', '.join(sorted(formats))}")
    if out.is_dir():
        raise ConfigError(f"--out {out} is a directory; give a file name such as fig.png")
    return out


def plot_runs(
    run_dirs: list[Path],
    out: Path,
    test_sets: tuple[str, ...] | None = None,
    log_scale: bool | None = None,
    band: str = "ci",
) -> Path:
    """Mean error per test set vs episodes (the paper's Fig. 5-6), one line per setup: runs are
    averaged only when they share environment, its configuration, learner and parameters (all
    but the seed; :func:`group_runs`), and are labelled by the learner and what differs between
    setups. The band is ``band`` (:func:`error_band`; named in the legend's title); only the
    named ``test_sets`` when given; a logarithmic error axis with ``log_scale``, linear with
    False, and when None logarithmic where a test set's errors span a decade or more.

    Every run is checked first (finished, complete rows, one per run identity); the runs of one
    setup must share their evaluation episodes; the figure's format is its suffix.

    Raises:
        ConfigError: a run cannot be plotted, runs of one setup were evaluated at different
            episodes, the band or the format is unknown (nothing is written).
    """
    out = figure_path(out)
    if band not in BANDS:
        raise ConfigError(f"--band must be one of {', '.join(BANDS)}, got {band!r}")
    groups = group_runs(_finished_runs(run_dirs))
    for label, runs in groups.items():
        _shared_episodes(label, runs)
    curves = {label: [_curves(run.rows) for run in runs] for label, runs in groups.items()}
    found = list(dict.fromkeys(name for runs in curves.values() for run in runs for name in run))
    test_sets = found if test_sets is None else [t for t in test_sets if t in found]
    if not test_sets:
        raise ConfigError(f"the runs have none of these test sets; they have {', '.join(found)}")
    envs = list(dict.fromkeys(run.env for runs in groups.values() for run in runs))
    fig, axes = _grid(len(test_sets))
    for ax, name in zip(axes, test_sets, strict=False):
        drawn = []
        for label, runs in curves.items():
            per_run = [run[name] for run in runs if name in run]
            if not per_run:
                continue
            episodes = per_run[0][0]
            values = np.array([c[1] for c in per_run])
            mean, low, high = error_band(values, band)
            (line,) = ax.plot(episodes, mean, label=f"{label} (n={len(per_run)})")
            if band != "none" and len(per_run) > 1:
                ax.fill_between(episodes, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
            drawn.append(values)
        ax.set_title(name)
        ax.set_xlabel("episodes")
        if log_scale or (
            log_scale is None and drawn and spans_decades(np.concatenate([v.ravel() for v in drawn]))
        ):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean error (normalised)")
    fig.suptitle(", ".join(envs), fontsize=10)
    fig.tight_layout()
    handles = {}
    for ax in axes[: len(test_sets)]:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(text, handle)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=min(2, len(handles)),
        fontsize=7,
        title=BANDS[band],
        title_fontsize=7,
    )
    return save_figure(fig, out, dpi=120)


def save_figure(fig: plt.Figure, out: Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``out`` (its directories made) and close it; an operating-system error
    (a full disk, no permission) becomes one line."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi, bbox_inches="tight")
    except OSError as err:
        raise rundir.system_error(err, "write the figure") from None
    finally:
        plt.close(fig)
    return out
