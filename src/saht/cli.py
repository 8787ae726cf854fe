"""The ``saht`` command: ``run``, ``plot``, ``envs``, ``learners``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from saht.errors import ConfigError, SahtError

__all__ = ["main", "DEFAULT_RUN"]

#: What ``saht run`` with no options does: a short run of the flagship setup.
DEFAULT_RUN: dict[str, Any] = dict(
    env="yumi-table",
    env_config=None,
    learner="sgim-pb",
    episodes=2000,
    eval_every=500,
    seed=0,
)


def _key_value(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip(), value


def _add_env_param_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--env-param",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="environment parameter (repeatable)",
    )


def _add_import_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=[],
        metavar="MODULE_OR_FILE",
        help="module or .py file registering your environments or learners (repeatable)",
    )


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="JSON file with run configuration keys")
    _add_import_argument(parser)
    parser.add_argument("--env", help=f"environment name (default {DEFAULT_RUN['env']})")
    parser.add_argument("--env-config", help="named environment configuration (preset)")
    _add_env_param_argument(parser)
    parser.add_argument("--learner", help=f"learner name (default {DEFAULT_RUN['learner']})")
    parser.add_argument(
        "--learner-param",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="learner parameter (repeatable)",
    )
    parser.add_argument("--episodes", type=int, help="number of episodes")
    parser.add_argument("--seed", type=int, help="the run's seed")
    parser.add_argument("--eval-every", type=int, help="evaluation period in episodes")
    parser.add_argument("--out", help="run directory (default runs/ENV__LEARNER__SEED)")
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        help="save the full state every N episodes (0: never); see `saht resume`",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``saht`` command."""
    parser = argparse.ArgumentParser(
        prog="saht",
        description="Intrinsically motivated strategic learning of sequences of motor policies.",
    )
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run one learner on one environment")
    _add_run_arguments(run)
    resume = sub.add_parser("resume", help="continue a run from its newest checkpoint")
    resume.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    _add_import_argument(resume)
    resume.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    plot = sub.add_parser("plot", help="plot mean error vs episodes for several runs")
    plot.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR")
    plot.add_argument("--out", type=Path, required=True, help="figure file (e.g. fig.png)")
    plot.add_argument("--log", action="store_true", help="logarithmic error axis")
    sub.add_parser("envs", help="list registered environments")
    sub.add_parser("learners", help="list registered learners")
    _add_sweep_parsers(sub)
    return parser


def _add_sweep_parsers(sub: argparse._SubParsersAction) -> None:
    """``saht sweep`` and ``saht report`` (see docs/sweeps.md)."""
    sweep = sub.add_parser("sweep", help="run every env x learner x seed combination on Dask")
    sweep.add_argument("--file", type=Path, help="JSON sweep specification (options override it)")
    sweep.add_argument("--env", help="environment name, or several separated by commas")
    sweep.add_argument("--env-config", help="named environment configuration (preset)")
    _add_env_param_argument(sweep)
    sweep.add_argument("--learners", help="learner names separated by commas")
    sweep.add_argument("--seeds", help="seeds, e.g. 0-9 or 0,3,5-7")
    sweep.add_argument("--episodes", type=int, help="episodes per run")
    sweep.add_argument("--eval-every", type=int, help="evaluation period in episodes")
    sweep.add_argument("--checkpoint-every", type=int, help="checkpoint period in episodes")
    _add_import_argument(sweep)
    sweep.add_argument("--out", type=Path, required=True, help="sweep directory")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address or scheduler file of an existing Dask cluster",
    )
    sweep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    report = sub.add_parser("report", help="tables, figures and tests of a sweep's runs")
    report.add_argument("sweep_dir", type=Path, metavar="SWEEP_DIR")
    report.add_argument(
        "--at",
        type=_episode_list,
        default=(),
        metavar="EPISODES",
        help="also compare the learners at these evaluation episodes, e.g. 1000,5000",
    )


def _episode_list(text: str) -> tuple[int, ...]:
    """``--at 1000,5000``: positive episode numbers separated by commas."""
    try:
        episodes = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected episodes separated by commas, got {text!r}") from None
    if any(e < 0 for e in episodes):
        raise argparse.ArgumentTypeError(f"episodes must be >= 0, got {text!r}")
    return episodes


def run_config_from_args(args: argparse.Namespace):
    """A RunConfig from ``saht run``'s options: defaults, then --config, then options."""
    from saht.experiment import RunConfig

    values: dict[str, Any] = dict(DEFAULT_RUN)
    if args.config is not None:
        try:
            loaded = json.loads(args.config.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ConfigError(f"cannot read config file {args.config}: {err}") from err
        if not isinstance(loaded, dict):
            raise ConfigError(f"config file {args.config} must hold a JSON object")
        if "env" in loaded and "env_config" not in loaded:
            values["env_config"] = None
        RunConfig.from_dict(loaded)  # rejects unknown keys, naming the valid ones
        values.update(loaded)
    if args.env is not None and args.env != values["env"]:
        values["env"], values["env_config"] = args.env, None
    for key in (
        "env_config",
        "learner",
        "episodes",
        "seed",
        "eval_every",
        "out",
        "checkpoint_every",
    ):
        value = getattr(args, key)
        if value is not None:
            values[key] = value
    values["imports"] = [*values.get("imports", []), *args.imports]
    values["env_params"] = {**values.get("env_params", {}), **dict(args.env_param)}
    values["learner_params"] = {**values.get("learner_params", {}), **dict(args.learner_param)}
    return RunConfig.from_dict(values)


def _cmd_run(args: argparse.Namespace) -> int:
    from saht.experiment import run_experiment

    config = run_config_from_args(args)
    summary = run_experiment(config, progress=not args.no_progress)
    errors = ", ".join(f"{k} {v:.4f}" for k, v in summary["final_error"].items())
    print(
        f"{config.run_dir}: {summary['episodes']} episodes in {summary['wall_seconds']:.1f} s "
        f"({summary['episodes_per_second']:.0f}/s); final error: {errors}"
    )
    return 0


def _cmd_resume(args: argparse.Namespace) -> int:
    from saht.experiment import resume_experiment

    from saht.plugins import import_user_modules

    import_user_modules(args.imports)
    summary = resume_experiment(args.run_dir, progress=not args.no_progress)
    print(
        f"{args.run_dir}: finished at {summary['episodes']} episodes; "
        f"mean final error {summary['mean_final_error']:.4f}"
    )
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from saht.plots import plot_runs

    print(plot_runs(args.run_dirs, args.out, log_scale=args.log))
    return 0


def _cmd_envs(_: argparse.Namespace) -> int:
    from saht.envs import registered

    for name, spec in sorted(registered().items()):
        presets = f" [configs: {', '.join(spec.presets)}]" if len(spec.presets) > 1 else ""
        print(f"{name:14s} {spec.description}{presets}")
    return 0


def _cmd_learners(_: argparse.Namespace) -> int:
    from saht.learners import registered_learners

    for name, spec in sorted(registered_learners().items()):
        print(f"{name:14s} {spec.description}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from saht.sweep import run_sweep, spec_from_options

    spec = spec_from_options(
        args.file,
        env=args.env,
        env_config=args.env_config,
        env_params=dict(args.env_param),
        learners=args.learners,
        seeds=args.seeds,
        episodes=args.episodes,
        eval_every=args.eval_every,
        checkpoint_every=args.checkpoint_every,
        imports=args.imports or None,
    )
    record = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    counts = ", ".join(f"{n} {s}" for s, n in sorted(record["counts"].items()))
    print(
        f"{args.out}: {len(record['runs'])} runs ({counts}) in {record['wall_seconds']:.1f} s; "
        f"status in {args.out / 'sweep.json'}"
    )
    return 1 if record["counts"].get("failed") else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from saht.report import write_report

    print(write_report(args.sweep_dir, at=args.at))
    return 0


COMMANDS = {
    "run": _cmd_run,
    "resume": _cmd_resume,
    "plot": _cmd_plot,
    "envs": _cmd_envs,
    "learners": _cmd_learners,
    "sweep": _cmd_sweep,
    "report": _cmd_report,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``saht`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return COMMANDS[args.command](args)
    except (ConfigError, SahtError) as err:
        print(f"saht: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("saht: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
