"""The ``saht`` command's subcommands: each turns its parsed options into a call of the layer
below (a run, a sweep, a report, a figure) and prints what it made."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from pathlib import Path
from typing import Any

from saht.cli.parsers import DEFAULT_RUN, _protocol_options
from saht.core.errors import ConfigError, SahtError

__all__ = ["COMMANDS", "run_config_from_args"]

#: What ``saht run`` runs when the learner was not chosen and the default one cannot run there.
FALLBACK_LEARNER = "sagg-riac"


def _config_file(path: Path) -> dict[str, Any]:
    """The run configuration keys of a ``--config`` file, with the shapes checked that merging
    with the options needs (a mapping for parameters, a list for imports)."""
    from saht.runs.experiment import RunConfig
    from saht.runs.rundir import read_json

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
    from saht.runs.experiment import RunConfig

    values: dict[str, Any] = dict(DEFAULT_RUN)
    loaded: dict[str, Any] = {}
    if args.config is not None:
        loaded = _config_file(args.config)
        if "env" in loaded and "env_config" not in loaded:
            values["env_config"] = None
        for budget, other in (("episodes", "primitives"), ("eval_every", "eval_every_primitives")):
            if loaded.get(other) is not None and budget not in loaded:
                values[budget] = None  # the file's unit replaces the default's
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
    if args.episodes is not None and "primitives" not in protocol:
        values["primitives"] = None  # --episodes replaces a --config file's budget in primitives
    if args.eval_every is not None and "eval_every_primitives" not in protocol:
        values["eval_every_primitives"] = None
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
    from saht.runs.plugins import import_user_modules, imported_environments

    import_user_modules(imports)
    found = imported_environments(imports)
    if found:
        raise ConfigError(
            f"--import registered the environments {', '.join(found)}; name one with --env "
            f"(without --env, saht runs {DEFAULT_RUN['env']})"
        )


def _cmd_run(args: argparse.Namespace) -> int:
    from saht.runs.experiment import run_experiment

    config = run_config_from_args(args)
    _check_eval_servers(config.env, args.eval_servers)
    resolved = _fall_back_from_the_default_learner(args, config)
    _say_own_policy_length(resolved)
    summary = run_experiment(
        resolved,
        progress=not args.no_progress,
        overwrite=args.overwrite,
        eval_workers=args.eval_workers,
        eval_servers=tuple(args.eval_servers),
        figures=not args.no_figures,
    )
    errors = ", ".join(f"{k} {v:.4f}" for k, v in summary["final_error"].items())
    print(
        f"{resolved.run_dir}: {summary['episodes']} episodes in {summary['wall_seconds']:.1f} s "
        f"({summary['episodes_per_second']:.0f}/s{_compiled(summary)}); final error: {errors}"
        f"{_warnings(summary)}"
    )
    return 0


def _check_eval_servers(env: str, servers: list[str]) -> None:
    """``--eval-server`` goes with a remote world, each a ``HOST:PORT`` (checked before any work)."""
    from saht.envs.remote import split_address

    if servers and not str(env).startswith("remote:"):
        raise ConfigError(f"--eval-server serves a remote run's world (--env remote:HOST:PORT), not {env!r}")
    for address in servers:
        split_address(address)


def _warnings(summary: dict[str, Any]) -> str:
    """``; warning: ...`` for each of the summary's ``warnings`` (e.g. CHIME keeping no model)."""
    return "".join(f"; warning: {line}" for line in summary.get("warnings", ()))


def _compiled(summary: dict[str, Any]) -> str:
    """``, after 11.8 s of numba compilation`` when the run compiled kernels (its first run)."""
    seconds = summary.get("compile_seconds", 0.0)
    return f" after {seconds:.1f} s of numba compilation" if seconds >= 0.05 else ""


def _fall_back_from_the_default_learner(args: argparse.Namespace, config):
    """The run resolved (:meth:`~saht.runs.config.RunConfig.resolve`). Where the learner was not
    chosen (no ``--learner``, none in ``--config``) and the default one cannot run on the
    environment (``sgim-pb`` needs teachers: a ``gym:`` world has none), run ``sagg-riac``
    instead, saying so on standard error."""
    from saht.learners.registry import capability_problem

    resolved = config.resolve()  # imports the user's modules, checks the names
    chosen = args.learner is not None or (args.config is not None and "learner" in _config_file(args.config))
    if chosen or config.learner != DEFAULT_RUN["learner"]:
        return resolved
    env = resolved.make_env()
    missing = [c for c in resolved.learner_spec.requires if capability_problem(env, c) is not None]
    if not missing:
        return resolved
    print(
        f"saht: the default learner {config.learner} needs {', '.join(missing)}, which {config.env} "
        f"lacks; running {FALLBACK_LEARNER} (choose one with --learner)",
        file=sys.stderr,
    )
    config.learner = FALLBACK_LEARNER
    return config.resolve()


def _say_own_policy_length(resolved) -> None:
    """On standard error, before the run: a learner whose own ``max_policy_length`` replaces the
    world's (CHIME's 12) says so (:func:`saht.learners.registry.own_length_note`)."""
    from saht.learners.registry import own_length_note

    config = resolved.config
    if "max_policy_length" not in resolved.learner_spec.defaults:
        return
    note = own_length_note(config.learner, resolved.make_env(), config.learner_params)
    if note is not None:
        print(f"saht: {note}", file=sys.stderr)


def _cmd_resume(args: argparse.Namespace) -> int:
    from saht.runs import rundir
    from saht.runs.experiment import resume_experiment
    from saht.runs.plugins import import_user_modules

    import_user_modules(args.imports)
    try:
        rundir.read_finished_run(args.run_dir)
        already = "already "
    except SahtError:
        already = ""
    summary = resume_experiment(
        args.run_dir,
        progress=not args.no_progress,
        eval_workers=args.eval_workers,
        eval_servers=tuple(args.eval_servers),
        figures=not args.no_figures,
    )
    print(
        f"{args.run_dir}: {already}finished at {summary['episodes']} episodes; "
        f"mean final error {summary['mean_final_error']:.4f}{_warnings(summary)}"
    )
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from saht.studies.exploration_plots import plot_coverage, plot_interest
    from saht.studies.plots import plot_runs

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
    from saht.runs.plugins import import_user_modules

    import_user_modules(args.imports)

    for name, spec in sorted(registered().items()):
        presets = f" [configs: {', '.join(spec.presets)}]" if len(spec.presets) > 1 else ""
        print(f"{name:14s} {spec.description}{presets}")
    for prefix, description in sorted(registered_families().items()):
        print(f"{prefix + ':ID':14s} {description}")
    return 0


def _cmd_learners(args: argparse.Namespace) -> int:
    from saht.learners import registered_learners
    from saht.runs.plugins import import_user_modules

    import_user_modules(args.imports)

    for name, spec in sorted(registered_learners().items()):
        print(f"{name:14s} {spec.description}")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    """Each parameter of a learner or an environment with its default value."""
    from saht.envs.registry import env_spec, registered, resolve_config
    from saht.learners import registered_learners
    from saht.learners.registry import parameter_table
    from saht.runs.plugins import import_user_modules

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
    from saht.studies.sweep import run_sweep, spec_from_options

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
        allow_unequal_budgets=True if args.allow_unequal_budgets else None,
        **_protocol_options(args),
    )
    for key, value in args.learner_param:
        learner, _, name = key.rpartition(":")
        if learner and learner not in spec.learners:
            raise ConfigError(f"--learner-param {key}: {learner!r} is not a learner of the sweep")
        for each in [learner] if learner else spec.learners:
            spec.learner_params[each] = {**spec.learner_params.get(each, {}), name: value}
    for note in spec.validate().unequal_budgets:  # said before any run
        print(f"saht: {note}; its report needs --allow-unequal-budgets", file=sys.stderr)
    record = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        figures=not args.no_figures,
    )
    counts = ", ".join(f"{n} {s}" for s, n in sorted(record["counts"].items()))
    print(
        f"{args.out}: {len(record['runs'])} runs ({counts}) in {record['wall_seconds']:.1f} s; "
        f"status in {args.out / 'sweep.json'}"
    )
    return 1 if record["counts"].get("failed") else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from saht.studies.report import power_report, write_report

    if args.effect is not None and not args.power:
        raise ConfigError("--effect is the effect of --power: give --power too")
    if args.power:
        for line in power_report(args.sweep_dir, args.effect, args.hypotheses, args.fractions):
            print(line)
        return 0
    path = write_report(
        args.sweep_dir,
        at=args.at,
        figures=not args.no_figures,
        margin=args.margin,
        allow_unequal_budgets=args.allow_unequal_budgets,
        hypotheses=args.hypotheses,
        fractions=args.fractions,
    )
    for line in _verdicts(path.parent):
        print(line)
    print(path)
    return 0


def _verdicts(report: Path) -> list[str]:
    """The report's verdict per declared hypothesis (its family named) and what is exploratory."""
    verdicts = report / "verdicts.txt"
    return verdicts.read_text().splitlines() if verdicts.is_file() else []


def _cmd_render(args: argparse.Namespace) -> int:
    import saht
    from saht.studies.render import check_render_options, render

    try:
        goal = [float(x) for x in args.goal.split(",")]
    except ValueError:
        raise ConfigError(f"--goal must be numbers separated by commas, got {args.goal!r}") from None
    check_render_options(args.out, args.fps, args.seed, args.dpi)
    path = render(saht.load(args.run_dir), args.subspace, goal, args.out, args.fps, args.seed, args.dpi)
    print(path)
    return 0


def _numbers(option: str, text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ConfigError(f"{option} must be numbers separated by commas, got {text!r}") from None


def _cmd_serve(args: argparse.Namespace) -> int:
    """Serve one registered world until SIGINT or SIGTERM (an emergency stop of its worlds)."""
    from saht.envs.registry import make
    from saht.envs.remote import split_address
    from saht.envs.remote.server import WorldServer, serve
    from saht.envs.remote.world import served_changes
    from saht.runs.plugins import import_user_modules, resolve_import

    split_address(args.bind)
    if args.env.startswith("remote:"):
        raise ConfigError("saht serve serves a registered world, not another server's (--env remote:...)")
    import_user_modules([resolve_import(name) for name in args.imports])
    params = dict(args.env_param)
    changed = served_changes(args.env, args.env_config, params)
    world = make(args.env, args.env_config, **params)  # every parameter checked before listening
    low, high = _numbers("--limit-low", args.limit_low), _numbers("--limit-high", args.limit_high)
    for option, bound in (("--limit-low", low), ("--limit-high", high)):
        if bound is not None and len(bound) != world.policy_space.dim:
            raise ConfigError(f"{option} needs {world.policy_space.dim} numbers (the primitive's dimensions)")
    first = [world]
    server = WorldServer(
        lambda: first.pop() if first else make(args.env, args.env_config, **params),
        args.env,
        changed,
        low,
        high,
        args.max_primitives,
        args.max_sessions,
        args.client_timeout,
    )
    serve(server, args.bind, ready=lambda where: print(f"saht serve: {args.env} on {where}", flush=True))
    print("saht serve: stopped", file=sys.stderr)
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    """Re-run a remote run's learner against its session log (no server contacted)."""
    from saht.envs.remote.connection import replaying
    from saht.runs import rundir
    from saht.runs.experiment import RunConfig, run_experiment

    run_dir = args.log.resolve().parent
    written = rundir.read_json(run_dir / "config.json", "run configuration (beside the session log)")
    if not isinstance(written, dict) or not isinstance(written.get("run"), dict):
        raise ConfigError(f"{run_dir}/config.json holds no run configuration")
    out = args.out if args.out is not None else run_dir.with_name(run_dir.name + "-replay")
    config = RunConfig.from_dict({**written["run"], "out": str(out), "log": None})
    with replaying(args.log):
        summary = run_experiment(config, progress=not args.no_progress, overwrite=args.overwrite)
    print(f"{out}: {summary['episodes']} episodes replayed from {args.log}")
    return 0


COMMANDS = {
    "serve": _cmd_serve,
    "replay": _cmd_replay,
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
