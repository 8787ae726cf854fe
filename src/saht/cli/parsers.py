"""The ``saht`` command's argument parsers: every subcommand, its options and their types."""

from __future__ import annotations

import argparse
import re
import sys
import json
from pathlib import Path
from typing import Any

from saht.runs.api import RUN_DEFAULTS

__all__ = ["DEFAULT_RUN", "build_parser"]

#: What ``saht run`` with no options does: a short run of the flagship setup (``saht.run``'s too).
DEFAULT_RUN: dict[str, Any] = RUN_DEFAULTS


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

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        """As argparse's, a value that starts with a minus sign and a digit given to an option
        taken as that option's value: ``--goal -0.73,0.2`` as ``--goal=-0.73,0.2`` (argparse
        alone takes ``-0.73,0.2`` for an unknown option)."""
        return super().parse_known_args(_negative_values_joined(args), namespace)


_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _negative_values_joined(args) -> list[str]:
    """``["--goal", "-0.73,0.2"]`` → ``["--goal=-0.73,0.2"]``; other arguments unchanged."""
    args = list(sys.argv[1:] if args is None else args)
    joined: list[str] = []
    for arg in args:
        previous = joined[-1] if joined else ""
        if _NEGATIVE.match(arg) and previous.startswith("--") and "=" not in previous and previous != "--":
            joined[-1] = f"{previous}={arg}"
        else:
            joined.append(arg)
    return joined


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
    _add_no_figures_argument(parser, "the run")


def _add_no_figures_argument(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument(
        "--no-figures",
        action="store_true",
        help=f"draw no figures at the end of {what} (no RUN_DIR/figures/, no matplotlib: faster; "
        "every other file is the same, and saht report or saht plot draw from them later)",
    )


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
    _add_no_figures_argument(resume, "the run")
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
    _add_remote_parsers(sub)
    _add_eval_workers_argument(run)
    _add_eval_workers_argument(resume)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, not {text!r}")
    return value


def _add_eval_workers_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--eval-workers",
        type=_positive_int,
        default=1,
        metavar="N",
        help="run the test-goal attempts on N environment instances at once (local processes; each "
        "opens its own session on a remote world); the results are those of the serial evaluation",
    )
    parser.add_argument(
        "--eval-server",
        dest="eval_servers",
        action="append",
        default=[],
        metavar="HOST:PORT",
        help="on a remote world: a server of the same world for the evaluation workers (repeatable; "
        "one worker per server at least)",
    )


def _add_remote_parsers(sub: argparse._SubParsersAction) -> None:
    """``saht serve`` and ``saht replay`` (see docs/environments/remote.md)."""
    serve = sub.add_parser(
        "serve", help="serve a registered environment to remote runs (--env remote:HOST:PORT)"
    )
    serve.add_argument(
        "--env", required=True, help="registered environment name (built in, gym:ID, --import)"
    )
    serve.add_argument("--env-config", help="named environment configuration (preset)")
    _add_env_param_argument(serve)
    _add_import_argument(serve)
    serve.add_argument(
        "--bind", required=True, metavar="HOST:PORT", help="where to listen (port 0: a free one)"
    )
    serve.add_argument(
        "--max-primitives", type=_positive_int, metavar="N", help="most primitives of one episode"
    )
    serve.add_argument("--limit-low", metavar="X,Y,...", help="lower bound of every primitive dimension")
    serve.add_argument("--limit-high", metavar="X,Y,...", help="upper bound of every primitive dimension")
    serve.add_argument("--max-sessions", type=_positive_int, default=8, help="worlds kept at once")
    serve.add_argument(
        "--client-timeout",
        type=_positive_float,
        default=60.0,
        help="halt the world of a client silent this many seconds (no command, no heartbeat)",
    )
    replay = sub.add_parser(
        "replay", help="re-run a remote run's learner against its session log, with no robot"
    )
    replay.add_argument("log", type=Path, metavar="LOG", help="the run's session.log")
    replay.add_argument("--out", type=Path, help="run directory to write (default: RUN_DIR-replay)")
    replay.add_argument("--overwrite", action="store_true", help="replace a replay already there")
    replay.add_argument("--no-progress", action="store_true", help="hide the progress bar")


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
    _add_no_figures_argument(sweep, "each run")
    sweep.add_argument(
        "--allow-unequal-budgets",
        action="store_true",
        help="run learners evaluated with different budgets K (their own) anyway, said at start; "
        "without it such a sweep is refused before any run",
    )
    report = sub.add_parser("report", help="tables, figures and tests of a sweep's runs")
    report.add_argument("sweep_dir", type=Path, metavar="SWEEP_DIR")
    report.add_argument(
        "--at",
        type=_episode_list,
        default=(),
        metavar="EPISODES",
        help="also compare the learners at these evaluation episodes, e.g. 1000,5000 (for runs "
        "budgeted in primitives: at these scheduled primitive counts, multiples of the evaluation period)",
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
    report.add_argument(
        "--hypotheses",
        type=Path,
        metavar="FILE",
        help="JSON file of the hypotheses declared before the runs (default: the sweep spec's)",
    )
    report.add_argument(
        "--fractions",
        type=_fraction_list,
        default=(0.25, 0.5),
        metavar="F",
        help="fractions of the budget at which to compare errors too (default 0.25,0.5)",
    )
    report.add_argument(
        "--power",
        action="store_true",
        help="print the seeds per learner needed for 80%% power, from this sweep as a pilot",
    )
    report.add_argument(
        "--effect",
        type=_positive_float,
        metavar="G",
        help="with --power: the standardised effect (Hedges' g) to detect (default: the pilot's)",
    )


def _fraction_list(text: str) -> tuple[float, ...]:
    """``--fractions 0.25,0.5``: numbers in (0, 1]."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = (-1.0,)
    if not all(0 < v <= 1 for v in values):
        raise argparse.ArgumentTypeError(f"expected fractions in (0, 1] separated by commas, not {text!r}")
    return values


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
