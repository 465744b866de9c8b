"""What every `bt-probe` command shares: the parser, exit statuses, run directories, backends.

A user's mistake (a bad file, an unknown name, a wrong option) is one line on stderr and exit
status 2, never a traceback. Importing this module loads nothing numerical: `validate`,
`render` and `nodes` stay light.
"""

from __future__ import annotations

import argparse
import datetime as dt
import logging
import re
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from bt_probe.errors import RunError

#: What the exit status of a walk says (also printed by `bt-probe --help`).
EXIT_STATUS = {
    "crossed": 0,
    "stopped": 1,  # stopped itself safely before the goal (neither foothold could be stood on)
    "usage": 2,  # bad input or usage: nothing was run
    "fell": 3,
    "timeout": 4,
    "fault": 5,  # the robot or a backend failed (a servo fault, Ctrl-C on hardware)
}
EXIT_HELP = (
    "exit status: 0 crossed · 1 stopped (safe, goal not reached)\n"
    "             2 bad input or usage · 3 fell · 4 timeout\n"
    "             5 fault (robot or backend) · 130 interrupted"
)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) and defaults shown in --help."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


class Formatter(argparse.HelpFormatter):
    """Shows each option's default, unless its help already says it or there is none;
    wraps descriptions line by line, keeping the line breaks they are written with."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        return "\n".join(
            textwrap.fill(line, width, initial_indent=indent, subsequent_indent=indent)
            if line.strip()
            else ""
            for line in text.splitlines()
        )

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "%(default)" in text or "default" in text.lower():
            return text
        default = action.default
        nothing = default is None or default is False or default == argparse.SUPPRESS
        if nothing or default == [] or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)" if text else "(default: %(default)s)"


def setup_logging(verbosity: int) -> None:
    """Configure logging once for the whole command: -v info, -vv debug, -q errors only."""
    level = {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO}.get(
        max(-1, min(verbosity, 2)), logging.DEBUG
    )
    logging.basicConfig(level=level, format="bt-probe: %(levelname)s: %(name)s: %(message)s")
    # Dask's own chatter (workers starting, closing) only when asked for with -vv
    for name in ("distributed", "dask"):
        logging.getLogger(name).setLevel(level if verbosity >= 2 else logging.ERROR)


# -- output directories ------------------------------------------------------------------


def add_out(parser: argparse.ArgumentParser, what: str, default: str | None) -> None:
    """`--out DIR` (`default` None: required) and `--force` to replace an earlier one."""
    if default is None:
        parser.add_argument("--out", type=Path, required=True, help=f"directory for the {what}")
    else:
        parser.add_argument(
            "--out",
            type=Path,
            default=None,
            help=f"directory for the {what} (default: {default}, a new one each time)",
        )
    parser.add_argument("--force", action="store_true", help=f"replace an earlier {what} in --out")


def default_run_dir(*parts: str) -> Path:
    """runs/<UTC time>-<parts>: a directory of its own for every run not given --out."""
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
    slug = "-".join(re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(p).stem) for p in parts if p)
    base = Path("runs") / f"{stamp}-{slug}"
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


# -- backends ----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Flag:
    dest: str
    option: Any  # BackendOption
    owners: tuple[str, ...]


_FLAGS_KEY = "_backend_flags"


def add_backend_arguments(
    parser: argparse.ArgumentParser,
    capabilities: Iterable[Any] = (),
    purpose: str = "",
    default: str | None = "kinematic",
    flag: str | None = "--backend",
) -> None:
    """`--backend NAME` from the backend table (those with `capabilities`), and every such
    backend's options as flags, in one group per backend. `flag=None`: the caller adds the
    option that names the backend (its dest must be `backend`)."""
    from bt_probe.robot import backend_table

    caps = tuple(capabilities)
    names = backend_table.with_capabilities(*caps) if caps else backend_table.names()
    if flag is not None:
        parser.add_argument(
            flag,
            dest="backend",
            default=default,
            metavar="NAME",
            help=f"where it runs: {', '.join(names)}" + (f" ({purpose})" if purpose else ""),
        )
    flags: dict[str, _Flag] = {}
    for name in names:
        entry = backend_table.entry(name)
        for o in entry.options:
            if o.flag in flags:
                known = flags[o.flag]
                if known.option.type is not o.type:
                    raise RunError(
                        f"backends {known.owners[0]!r} and {name!r} both take {o.flag} "
                        "with different types"
                    )
                flags[o.flag] = _Flag(known.dest, known.option, (*known.owners, name))
            else:
                flags[o.flag] = _Flag(f"backend_{o.name}", o, (name,))
    groups: dict[tuple[str, ...], argparse._ArgumentGroup] = {}
    for flag, f in flags.items():
        if f.owners not in groups:
            title = " and ".join(f.owners) + " backend options"
            groups[f.owners] = parser.add_argument_group(title)
        group = groups[f.owners]
        shown = (
            "" if f.option.required or f.option.type is bool else f" (default: {f.option.default})"
        )
        text = (f.option.help or "") + shown
        if f.option.type is bool:
            group.add_argument(flag, dest=f.dest, action="store_const", const=True, help=text)
        else:
            group.add_argument(flag, dest=f.dest, metavar=f.option.type.__name__.upper(), help=text)
    parser.set_defaults(**{_FLAGS_KEY: tuple(flags.values())})


def options_by_backend(
    args: argparse.Namespace, backends: tuple[str, ...]
) -> dict[str, dict[str, Any]]:
    """Each of `backends`' given options; one line for a flag none of them takes."""
    out: dict[str, dict[str, Any]] = {b: {} for b in backends}
    for f in getattr(args, _FLAGS_KEY, ()):
        value = getattr(args, f.dest, None)
        if value is None:
            continue
        mine = [b for b in backends if b in f.owners]
        if not mine:
            owners = " and ".join(f.owners)
            raise RunError(
                f"{f.option.flag} is an option of the {owners} backend, not of "
                f"{', '.join(backends)}"
            )
        for b in mine:
            out[b][f.option.name] = value
    return out


def backend_options(args: argparse.Namespace) -> dict[str, Any]:
    """The options given for `args.backend`; one line naming the flag when a given flag
    belongs to another backend, or there is none (values are checked when it is built)."""
    out: dict[str, Any] = {}
    for f in getattr(args, _FLAGS_KEY, ()):
        value = getattr(args, f.dest, None)
        if value is None:
            continue
        if args.backend not in f.owners:
            owners = " and ".join(f.owners)
            chosen = f"not {args.backend}" if args.backend else "and none was chosen"
            raise RunError(f"{f.option.flag} is an option of the {owners} backend, {chosen}")
        out[f.option.name] = value
    return out


# -- engines -----------------------------------------------------------------------------


def add_reports_argument(parser: argparse.ArgumentParser) -> None:
    """--reports: which runs of an experiment or campaign get a report.html."""
    from bt_probe.run.report.per_run import DEFAULT_POLICY, REPORT_POLICIES

    parser.add_argument(
        "--reports",
        choices=REPORT_POLICIES,
        default=DEFAULT_POLICY,
        help="write runs/<run>/report.html for every run (all, the default; the reports share "
        "one copy of Plotly's script), only for the runs that fell, timed out, faulted, raised "
        "an alert or missed a collapse (failed), or for none",
    )


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """`--workers N` and `--scheduler tcp://HOST:PORT`: where many runs are walked."""
    g = parser.add_argument_group("engine (many runs at once; bt_probe.run.engine)")
    g.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes on this machine (a Dask LocalCluster; 1: this process)",
    )
    g.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask cluster (tcp://HOST:PORT, from `dask scheduler`) instead",
    )


def engine_spec(args: argparse.Namespace) -> Any:
    """The EngineSpec the engine flags ask for; one line when they make no sense."""
    from bt_probe.run.engine import EngineSpec

    if args.workers < 1:
        raise RunError(f"--workers must be at least 1, got {args.workers}")
    if args.scheduler is not None and args.workers != 1:
        raise RunError("give --workers or --scheduler, not both (the cluster has its workers)")
    return EngineSpec(args.workers, args.scheduler).check()
