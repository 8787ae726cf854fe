"""Figures of SPEC §8 from runs: error curves with seed bands, strategy and policy-length choice,
the procedure-use matrix (the discovered hierarchy)."""

from __future__ import annotations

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
    "write_run_figures",
    "plot_runs",
    "read_evaluation",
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


def write_run_figures(run_dir: Path, learner, results) -> None:
    """All figures of one run into ``run_dir/figures``."""
    figures = Path(run_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    plot_evaluation(
        results,
        figures / "evaluation.png",
        f"{learner.name} on {type(learner.env).__name__}, seed {learner.seed}",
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
    """The finished runs to plot, each checked; they must be comparable (one per run identity,
    the same final episode).

    Raises:
        ConfigError: naming the first run that is missing, damaged, a copy or ends elsewhere.
    """
    runs = []
    for run_dir in run_dirs:
        try:
            runs.append(rundir.read_finished_run(Path(run_dir)))
        except SahtError as err:
            raise ConfigError(f"{run_dir}: {err}") from None
    _, left_out = rundir.comparable_runs(runs)
    if left_out:
        path, reason = left_out[0]
        raise ConfigError(f"{path}: {reason}; plot runs that can be compared")
    final = {r.final_episode for r in runs}
    if len(final) > 1:
        raise ConfigError(f"the runs end at different episodes ({', '.join(map(str, sorted(final)))})")
    if len({tuple(dict.fromkeys(row[0] for row in r.rows)) for r in runs}) > 1:
        raise ConfigError("the runs were evaluated at different episodes (another --eval-every)")
    return runs


#: The figure formats ``saht plot --out`` writes (by file suffix); others are refused.
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff")


def _figure_path(out: Path) -> Path:
    """``out``, if matplotlib can write its format (named by its suffix)."""
    out = Path(out)
    formats = [f for f in FIGURE_FORMATS if f in FigureCanvasBase.get_supported_filetypes()]
    if out.suffix[1:].lower() not in formats:
        raise ConfigError(f"--out {out}: the figure format must be one of {', '.join(sorted(formats))}")
    if out.is_dir():
        raise ConfigError(f"--out {out} is a directory; give a file name such as fig.png")
    return out


def plot_runs(
    run_dirs: list[Path], out: Path, test_sets: tuple[str, ...] | None = None, log_scale: bool = False
) -> Path:
    """Mean error per test set vs episodes, one line per learner with a min–max band over seeds
    (the paper's Fig. 5-6); only the named ``test_sets`` when given; a logarithmic error axis
    with ``log_scale`` (errors that fall from 1 to 10⁻³ stay readable).

    Every run is checked first (finished, complete rows, one per run identity, the same final
    episode); the figure's format is its suffix.

    Raises:
        ConfigError: a run cannot be plotted, or the format is unknown (nothing is written).
    """
    out = _figure_path(out)
    groups: dict[str, list[dict]] = defaultdict(list)
    for run in _finished_runs(run_dirs):
        groups[run.learner].append(_curves(run.rows))
    found = sorted({name for runs in groups.values() for run in runs for name in run})
    test_sets = found if test_sets is None else [t for t in test_sets if t in found]
    fig, axes = _grid(len(test_sets))
    for ax, name in zip(axes, test_sets, strict=False):
        for label, runs in groups.items():
            curves = [run[name] for run in runs if name in run]
            if not curves:
                continue
            n = min(len(c[0]) for c in curves)
            episodes = curves[0][0][:n]
            values = np.array([c[1][:n] for c in curves])
            mean = values.mean(axis=0)
            (line,) = ax.plot(episodes, mean, label=f"{label} (n={len(curves)})")
            ax.fill_between(
                episodes, values.min(axis=0), values.max(axis=0), color=line.get_color(), alpha=0.2
            )
        ax.set_title(name)
        ax.set_xlabel("episodes")
        if log_scale:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean error (normalised)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120)
    except OSError as err:
        raise rundir.system_error(err, "write the figure") from None
    finally:
        plt.close(fig)
    return out
