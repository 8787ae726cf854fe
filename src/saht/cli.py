"""The ``saht`` command: ``run``, ``resume``, ``plot``, ``envs``, ``learners``, ``sweep``, ``report``.

Exit status: 0 success; 1 a sweep with failed runs, or a command stopped by ``SystemExit`` from
user code (an environment, an imported module); 2 an input error or a refused or unwritable
output (one line on standard error, nothing changed); 3 a run stopped because more of its
episodes failed than ``--max-failed-fraction`` allows; 130 interrupted.
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from saht.api import RUN_DEFAULTS
from saht.errors import ConfigError, SahtError, TooManyFailures

__all__ = ["main", "DEFAULT_RUN"]

#: What ``saht run`` with no options does: a short run of the flagship setup (``saht.run``'s too).
DEFAULT_RUN: dict[str, Any] = RUN_DEFAULTS
#: What ``saht run`` runs when the learner was not chosen and the default one cannot run there.
FALLBACK_LEARNER = "sagg-riac"


class _UsageError(Exception):
    """A command line that argparse cannot parse (reported in one line, exit status 2)."""


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help that shows each option's default, where it has one of its own."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default in (None, [], False, argparse.SUPPRESS) or "%(default)" in (action.help or ""):
            return action.help or ""
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage text) and do not exit."""

    def error(self, message: str):  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message}")


def _key_value(text: str) -> tuple[str, Any]:
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    except RecursionError:
        raise argparse.ArgumentTypeError(f"the value of {key.strip()!r} is nested too deeply") from None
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
    parser.add_argument(
        "--episodes", type=int, help=f"number of episodes (default {DEFAULT_RUN['episodes']})"
    )
    parser.add_argument("--seed", type=int, help=f"the run's seed (default {DEFAULT_RUN['seed']})")
    parser.add_argument(
        "--eval-every", type=int, help=f"evaluation period in episodes (default {DEFAULT_RUN['eval_every']})"
    )
    _add_protocol_arguments(parser)
    parser.add_argument(
        "--out",
        help="run directory (default runs/ENV__LEARNER__SEED, with __HASH of the parameters that are "
        "not at their defaults)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        help="save the full state every N episodes (0: never, the default); see `saht resume`",
    )
    parser.add_argument(
        "--max-failed-fraction",
        type=float,
        metavar="F",
        help="stop the run (exit status 3) when more than this fraction of its episodes failed "
        "(default 0.5; 1: never)",
    )
    parser.add_argument(
        "--outside-box",
        choices=("fail", "clip"),
        help="an outcome outside its box is a failed episode (fail, default) or is clipped and counted",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run that --out already holds (removed whole first); without it such a "
        "directory is refused",
    )
    parser.add_argument(
        "--log",
        choices=("tensorboard",),
        help="live logging as the run goes: TensorBoard event files in RUN_DIR/tensorboard/ "
        '(needs pip install "saht[log]")',
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``saht`` command."""
    import saht

    parser = _Parser(
        prog="saht",
        description="Intrinsically motivated strategic learning of sequences of motor policies.",
    )
    parser.add_argument("--version", action="version", version=f"saht {saht.__version__}")
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run one learner on one environment", formatter_class=_Formatter)
    _add_run_arguments(run)
    resume = sub.add_parser("resume", help="continue a run from its newest checkpoint")
    resume.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    _add_import_argument(resume)
    resume.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    plot = sub.add_parser(
        "plot",
        help="plot mean error vs episodes for several runs, or one run's coverage or interest maps",
        formatter_class=_Formatter,
    )
    plot.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR")
    plot.add_argument("--out", type=Path, required=True, help="figure file (e.g. fig.png)")
    kind = plot.add_mutually_exclusive_group()
    kind.add_argument(
        "--coverage",
        action="store_true",
        help="one run: the outcomes reached per subspace, coloured by episode",
    )
    kind.add_argument(
        "--interest",
        action="store_true",
        help="one run: its interest maps' regions coloured by interest at chosen episodes",
    )
    plot.add_argument(
        "--at",
        type=_episode_list,
        metavar="EPISODES",
        help="with --interest: episodes to draw, e.g. 0,5000,25000 (default: four over the run)",
    )
    plot.add_argument(
        "--strategy", help="with --interest: colour by this strategy's interest (default: the largest)"
    )
    plot.add_argument(
        "--map", action="append", dest="maps", help="with --interest: only this map (repeatable), e.g. R"
    )
    scale = plot.add_mutually_exclusive_group()
    scale.add_argument("--log", action="store_const", const=True, dest="log", help="logarithmic error axis")
    scale.add_argument("--linear", action="store_const", const=False, dest="log", help="linear error axis")
    plot.add_argument(
        "--x",
        choices=("episodes", "primitives"),
        dest="x_axis",
        help="horizontal axis: episodes, or primitives executed by learning (default: primitives when "
        "every run's budget is in primitives)",
    )
    _add_unequal_argument(plot)
    plot.add_argument(
        "--band",
        choices=("ci", "minmax", "sd", "none"),
        default="ci",
        help="band around the mean over seeds: 95%% bootstrap interval of the mean (ci), min-max, "
        "mean ± sd, or none",
    )
    _add_import_argument(sub.add_parser("envs", help="list registered environments"))
    _add_import_argument(sub.add_parser("learners", help="list registered learners"))
    params = sub.add_parser(
        "params", help="list a learner's or an environment's parameters and their defaults"
    )
    params.add_argument("name", metavar="NAME", help="a registered learner or environment name")
    params.add_argument("--env-config", help="the environment's named configuration (default: its default)")
    _add_import_argument(params)
    _add_sweep_parsers(sub)
    _add_render_parser(sub)
    return parser


def _add_protocol_arguments(parser: argparse.ArgumentParser) -> None:
    """The fair protocol's options of ``saht run`` and ``saht sweep`` (docs/protocol.md)."""
    parser.add_argument(
        "--primitives",
        type=int,
        metavar="N",
        help="budget in primitives executed by learning instead of --episodes (the run stops at the "
        "first episode boundary at or after N)",
    )
    parser.add_argument(
        "--eval-every-primitives",
        type=int,
        metavar="M",
        help="evaluation period in primitives executed by learning instead of --eval-every",
    )
    parser.add_argument(
        "--eval-budget",
        type=int,
        metavar="K",
        help="most primitives one test-goal attempt may execute, the same for every learner compared "
        "(default: each learner's own)",
    )
    parser.add_argument(
        "--eval-repeats",
        type=int,
        metavar="R",
        help="attempts averaged per test goal, each from its own reset (default: 1 on deterministic "
        "worlds, 3 on stochastic ones)",
    )


def _protocol_options(args: argparse.Namespace) -> dict[str, Any]:
    """The protocol options given on the command line (those not None)."""
    keys = ("primitives", "eval_every_primitives", "eval_budget", "eval_repeats")
    return {key: getattr(args, key) for key in keys if getattr(args, key) is not None}


def _add_sweep_parsers(sub: argparse._SubParsersAction) -> None:
    """``saht sweep`` and ``saht report`` (see docs/sweeps.md)."""
    sweep = sub.add_parser(
        "sweep", help="run every env x learner x seed combination on Dask", formatter_class=_Formatter
    )
    sweep.add_argument("--file", type=Path, help="JSON sweep specification (options override it)")
    sweep.add_argument("--env", help="environment name, or several separated by commas")
    sweep.add_argument("--env-config", help="named environment configuration (preset)")
    _add_env_param_argument(sweep)
    sweep.add_argument("--learners", help="learner names separated by commas")
    sweep.add_argument(
        "--learner-param",
        type=_key_value,
        action="append",
        default=[],
        metavar="[LEARNER:]KEY=VALUE",
        help="learner parameter of every learner of the sweep, or of LEARNER only (repeatable)",
    )
    sweep.add_argument("--seeds", help="seeds, e.g. 0-9 or 0,3,5-7")
    sweep.add_argument("--episodes", type=int, help="episodes per run")
    sweep.add_argument("--eval-every", type=int, help="evaluation period in episodes")
    sweep.add_argument("--checkpoint-every", type=int, help="checkpoint period in episodes")
    _add_protocol_arguments(sweep)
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
    report.add_argument("--no-figures", action="store_true", help="tables and report.md only (faster)")
    _add_unequal_argument(report)
    report.add_argument(
        "--margin",
        type=_positive_float,
        default=0.1,
        metavar="M",
        help="non-inferiority margin, relative to the better mean of each pair (default 0.1)",
    )


def _positive_float(text: str) -> float:
    """``--margin 0.1``: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 < value < float("inf"):  # nan fails too
        raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}")
    return value


def _add_unequal_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--allow-unequal-budgets",
        action="store_true",
        help="compare runs of different budget units or evaluation budgets K (said in the output)",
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


def _config_file(path: Path) -> dict[str, Any]:
    """The run configuration keys of a ``--config`` file, with the shapes checked that merging
    with the options needs (a mapping for parameters, a list for imports)."""
    from saht.experiment import RunConfig
    from saht.rundir import read_json

    loaded = read_json(path, "config file")
    if not isinstance(loaded, dict):
        raise ConfigError(f"config file {path} must hold a JSON object, not {type(loaded).__name__}")
    RunConfig.from_dict(loaded)  # rejects unknown keys, naming the valid ones
    for key in ("env_params", "learner_params"):
        if key in loaded and not isinstance(loaded[key], dict):
            raise ConfigError(f"config file {path}: {key} must be a mapping of names to values")
    if "imports" in loaded and not isinstance(loaded["imports"], list):
        raise ConfigError(f"config file {path}: imports must be a list of module names or .py files")
    return loaded


def run_config_from_args(args: argparse.Namespace):
    """A RunConfig from ``saht run``'s options: defaults, then --config, then options."""
    from saht.experiment import RunConfig

    values: dict[str, Any] = dict(DEFAULT_RUN)
    loaded: dict[str, Any] = {}
    if args.config is not None:
        loaded = _config_file(args.config)
        if "env" in loaded and "env_config" not in loaded:
            values["env_config"] = None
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
        "max_failed_fraction",
        "outside_box",
        "log",
    ):
        value = getattr(args, key)
        if value is not None:
            values[key] = value
    protocol = _protocol_options(args)
    if "primitives" in protocol and args.episodes is None:
        values["episodes"] = None  # the default budget in episodes gives way to --primitives
    if "eval_every_primitives" in protocol and args.eval_every is None:
        values["eval_every"] = None
    values.update(protocol)
    values["imports"] = [*values.get("imports", []), *args.imports]
    values["env_params"] = {**values.get("env_params", {}), **dict(args.env_param)}
    values["learner_params"] = {**values.get("learner_params", {}), **dict(args.learner_param)}
    if args.env is None and "env" not in loaded:
        _refuse_unnamed_environment(values["imports"])
    return RunConfig.from_dict(values)


def _refuse_unnamed_environment(imports: list[str]) -> None:
    """``saht run --import my_env.py`` without ``--env``: refuse, listing what the imports
    registered, rather than run the default environment."""
    from saht.plugins import import_user_modules, imported_environments

    import_user_modules(imports)
    found = imported_environments(imports)
    if found:
        raise ConfigError(
            f"--import registered the environments {', '.join(found)}; name one with --env "
            f"(without --env, saht runs {DEFAULT_RUN['env']})"
        )


def _cmd_run(args: argparse.Namespace) -> int:
    from saht.experiment import run_experiment

    config = run_config_from_args(args)
    _fall_back_from_the_default_learner(args, config)
    summary = run_experiment(config, progress=not args.no_progress, overwrite=args.overwrite)
    errors = ", ".join(f"{k} {v:.4f}" for k, v in summary["final_error"].items())
    print(
        f"{config.run_dir}: {summary['episodes']} episodes in {summary['wall_seconds']:.1f} s "
        f"({summary['episodes_per_second']:.0f}/s{_compiled(summary)}); final error: {errors}"
    )
    return 0


def _compiled(summary: dict[str, Any]) -> str:
    """``, after 11.8 s of numba compilation`` when the run compiled kernels (its first run)."""
    seconds = summary.get("compile_seconds", 0.0)
    return f" after {seconds:.1f} s of numba compilation" if seconds >= 0.05 else ""


def _fall_back_from_the_default_learner(args: argparse.Namespace, config) -> None:
    """Where the learner was not chosen (no ``--learner``, none in ``--config``) and the default
    one cannot run on the environment (``sgim-pb`` needs teachers: a ``gym:`` world has none),
    run ``sagg-riac`` instead, saying so on standard error."""
    from saht.envs.registry import make
    from saht.learners.registry import capability_problem, learner_spec

    chosen = args.learner is not None or (args.config is not None and "learner" in _config_file(args.config))
    if chosen or config.learner != DEFAULT_RUN["learner"]:
        return
    config.validate()  # imports the user's modules, checks the names
    env = make(config.env, config.env_config, **config.env_params)
    missing = [c for c in learner_spec(config.learner).requires if capability_problem(env, c) is not None]
    if missing:
        print(
            f"saht: the default learner {config.learner} needs {', '.join(missing)}, which {config.env} "
            f"lacks; running {FALLBACK_LEARNER} (choose one with --learner)",
            file=sys.stderr,
        )
        config.learner = FALLBACK_LEARNER


def _cmd_resume(args: argparse.Namespace) -> int:
    from saht import rundir
    from saht.experiment import resume_experiment
    from saht.plugins import import_user_modules

    import_user_modules(args.imports)
    try:
        rundir.read_finished_run(args.run_dir)
        already = "already "
    except SahtError:
        already = ""
    summary = resume_experiment(args.run_dir, progress=not args.no_progress)
    print(
        f"{args.run_dir}: {already}finished at {summary['episodes']} episodes; "
        f"mean final error {summary['mean_final_error']:.4f}"
    )
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from saht.exploration_plots import plot_coverage, plot_interest
    from saht.plots import plot_runs

    one_run = "--coverage" if args.coverage else "--interest" if args.interest else None
    if one_run is None:
        for option in ("at", "strategy", "maps"):
            if getattr(args, option):
                raise ConfigError(f"--{option.rstrip('s')} goes with --interest")
        print(
            plot_runs(
                args.run_dirs,
                args.out,
                log_scale=args.log,
                band=args.band,
                x=args.x_axis,
                allow_unequal_budgets=args.allow_unequal_budgets,
            )
        )
        return 0
    if len(args.run_dirs) != 1:
        raise ConfigError(f"{one_run} draws one run, got {len(args.run_dirs)}")
    if args.coverage:
        print(plot_coverage(args.run_dirs[0], args.out))
        return 0
    at = list(args.at) if args.at else None
    print(plot_interest(args.run_dirs[0], args.out, at=at, strategy=args.strategy, maps=args.maps))
    return 0


def _cmd_envs(args: argparse.Namespace) -> int:
    from saht.envs import registered
    from saht.envs.registry import registered_families
    from saht.plugins import import_user_modules

    import_user_modules(args.imports)

    for name, spec in sorted(registered().items()):
        presets = f" [configs: {', '.join(spec.presets)}]" if len(spec.presets) > 1 else ""
        print(f"{name:14s} {spec.description}{presets}")
    for prefix, description in sorted(registered_families().items()):
        print(f"{prefix + ':ID':14s} {description}")
    return 0


def _cmd_learners(args: argparse.Namespace) -> int:
    from saht.learners import registered_learners
    from saht.plugins import import_user_modules

    import_user_modules(args.imports)

    for name, spec in sorted(registered_learners().items()):
        print(f"{name:14s} {spec.description}")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    """Each parameter of a learner or an environment with its default value."""
    from saht.envs.registry import env_spec, registered, resolve_config
    from saht.learners import registered_learners
    from saht.learners.registry import parameter_table
    from saht.plugins import import_user_modules

    import_user_modules(args.imports)
    name = args.name
    if name in registered_learners():
        for key, default, description in parameter_table(name):
            print(f"{key:30s} {json.dumps(default, default=list):12s} {description}".rstrip())
        return 0
    if name in registered() or ":" in name:
        env_spec(name)
        values = resolve_config(name, args.env_config)
        signature = inspect.signature(env_spec(name).factory).parameters
        for key, parameter in signature.items():
            default = values.get(key, parameter.default)
            shown = "(required)" if default is inspect.Parameter.empty else json.dumps(default, default=list)
            print(f"{key:22s} {shown}")
        return 0
    raise ConfigError(
        f"unknown learner or environment {name!r}; see saht learners and saht envs for the registered names"
        + ("" if args.imports else " (for your own, add --import MODULE_OR_FILE)")
    )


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
        **_protocol_options(args),
    )
    for key, value in args.learner_param:
        learner, _, name = key.rpartition(":")
        if learner and learner not in spec.learners:
            raise ConfigError(f"--learner-param {key}: {learner!r} is not a learner of the sweep")
        for each in [learner] if learner else spec.learners:
            spec.learner_params[each] = {**spec.learner_params.get(each, {}), name: value}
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

    print(
        write_report(
            args.sweep_dir,
            at=args.at,
            figures=not args.no_figures,
            margin=args.margin,
            allow_unequal_budgets=args.allow_unequal_budgets,
        )
    )
    return 0


def _add_render_parser(sub: argparse._SubParsersAction) -> None:
    """``saht render`` (see docs/tutorial.md)."""
    render = sub.add_parser(
        "render", help="animate what a run's learner does for a goal (best policy or plan) as a GIF"
    )
    render.add_argument("run_dir", type=Path, metavar="RUN")
    render.add_argument("--subspace", required=True, help="the goal's outcome subspace")
    render.add_argument("--goal", required=True, metavar="X,Y", help="the goal, numbers separated by commas")
    render.add_argument("--out", type=Path, required=True, help="GIF file to write")
    render.add_argument("--fps", type=float, default=2.0, help="frames per second (default 2)")
    render.add_argument("--seed", type=int, default=0, help="the environment's reset seed (default 0)")
    render.add_argument("--dpi", type=int, default=72, help="resolution (default 72)")


def _cmd_render(args: argparse.Namespace) -> int:
    import saht
    from saht.render import check_render_options, render

    try:
        goal = [float(x) for x in args.goal.split(",")]
    except ValueError:
        raise ConfigError(f"--goal must be numbers separated by commas, got {args.goal!r}") from None
    check_render_options(args.out, args.fps, args.seed, args.dpi)
    path = render(saht.load(args.run_dir), args.subspace, goal, args.out, args.fps, args.seed, args.dpi)
    print(path)
    return 0


COMMANDS = {
    "run": _cmd_run,
    "resume": _cmd_resume,
    "plot": _cmd_plot,
    "envs": _cmd_envs,
    "learners": _cmd_learners,
    "params": _cmd_params,
    "sweep": _cmd_sweep,
    "report": _cmd_report,
    "render": _cmd_render,
}


def _error(message: object, status: int) -> int:
    """Print one line ``saht: error: ...`` on standard error; return ``status``."""
    lines = str(message).strip().splitlines() or [type(message).__name__]
    print(f"saht: error: {lines[0]}", file=sys.stderr)
    return status


def _exit_origin(err: SystemExit) -> str:
    """Where a ``SystemExit`` was raised: ``Class.method() (file.py:12)``."""
    tb = err.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is None:
        return "user code"
    frame = tb.tb_frame
    owner = frame.f_locals.get("self")
    where = f"{type(owner).__name__}." if owner is not None else ""
    return f"{where}{frame.f_code.co_name}() ({Path(frame.f_code.co_filename).name}:{tb.tb_lineno})"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``saht`` console script; returns the exit status (see the module)."""
    from saht.rundir import system_error

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        return _error(err, 2)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return COMMANDS[args.command](args)
    except TooManyFailures as err:
        return _error(err, 3)
    except (ConfigError, SahtError) as err:
        return _error(err, 2)
    except OSError as err:
        return _error(system_error(err, "read or write"), 2)
    except RecursionError:
        return _error("an input is nested too deeply", 2)
    except SystemExit as err:
        return _error(
            f"SystemExit({err.code!r}) raised in {_exit_origin(err)} stopped saht {args.command}", 1
        )
    except KeyboardInterrupt:
        print("saht: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
