"""The ``afford`` command line (argparse), one module per command.

Each module in this package adds its command with ``register(subparsers)`` and sets ``func``
(``args -> exit status``); :data:`COMMANDS` lists them in the order ``afford --help`` shows.

Exit status: 0 on success, 1 when a command's answer is "no" (``rules check`` found errors, ...),
2 for bad input or usage (one line ``afford: error: ...`` on stderr, no traceback; set
``AFFORD_DEBUG=1`` for the traceback), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

from afford.cli._common import PROG
from afford.errors import AffordError

COMMANDS = (
    "extract",
    "demo",
    "rules",
    "register",
    "reach",
    "validate",
    "oac",
    "test",
    "experiment",
    "serve",
)
"""Modules of :mod:`afford.cli` that each add one command (or a group of them)."""

__all__ = ["COMMANDS", "build_parser", "main", "run"]


def build_parser(commands: Sequence[str] = COMMANDS) -> argparse.ArgumentParser:
    """The ``afford`` argument parser with the sub-commands ``commands`` (default: every one)
    registered."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Whole-body loco-manipulation affordances from depth data "
        "(Kaiser et al., Humanoids 2015).",
        epilog="Run 'afford COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    subparsers = parser.add_subparsers(title="commands", dest="command", metavar="COMMAND")
    for name in commands:
        importlib.import_module(f"afford.cli.{name}").register(subparsers)
    return parser


class _Version(argparse.Action):
    """``--version``: the version read when asked (``afford.__version__`` loads the package
    metadata, 50-70 ms that no other command needs)."""

    def __call__(self, parser, namespace, values, option_string=None):
        import afford

        print(f"{PROG} {afford.__version__}")
        parser.exit()


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else ""
        text = f"{where}: {exc.strerror}" if where else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


#: numpy's BLAS (OpenBLAS in numpy's wheels) runs on one thread in the ``afford`` command unless
#: the user sets this variable: afford's products are small (3x3 scatter matrices, K x 3 by
#: 3 x block scoring), below what a second BLAS thread speeds up, and that thread spins while
#: it waits. One recorded frame, ``--path grid``: 0.91-1.04 s CPU against 1.39-1.53 s, and
#: 5-15 % less wall time (docs/performance.md, 2026-12-17 session 6).
#: ``OPENBLAS_NUM_THREADS=2`` restores numpy's default here.
BLAS_THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"


def run() -> None:
    """The ``afford`` console script (and ``python -m afford``): `main` with numpy's BLAS on one
    thread unless `BLAS_THREADS_VARIABLE` is set; it must be set before numpy is imported."""
    os.environ.setdefault(BLAS_THREADS_VARIABLE, "1")
    raise SystemExit(main())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``afford`` command line; returns the exit status.

    ``afford COMMAND ...`` registers that command only: the others' modules and defaults are
    not imported (10-30 ms of every fresh process); anything else (``--help``, ``--version``, a
    misspelt command) gets the full parser."""
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser((words[0],) if words and words[0] in COMMANDS else COMMANDS)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    func = getattr(args, "func", None)
    if func is None:  # a command group without its sub-command: show that group's help
        target = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction) and args.command in action.choices:
                target = action.choices[args.command]
        target.print_help(sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `afford extract x --json - | head`
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 1
    except (AffordError, OSError) as exc:
        if os.environ.get("AFFORD_DEBUG"):
            raise
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug in afford: say so in one line, keep the traceback opt-in
        if os.environ.get("AFFORD_DEBUG"):
            raise
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {_one_line(exc)} "
            "(a bug in afford; AFFORD_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
