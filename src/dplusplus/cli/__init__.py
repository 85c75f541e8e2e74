"""The ``dpp`` command line.

Exit codes (a stable contract): 0 found / reached; 1 ``scen`` mismatch, or
``bench``: a suite missed one of its targets;
2 bad input (one line on stderr: :class:`~dplusplus.errors.InputError`, which
:class:`~dplusplus.world.grid.MapError` is, or a file that cannot be read or
written) or a missing extra (:class:`~dplusplus.extras.MissingExtraError`: a
command or option needs an optional extra that is not installed; checked
before any work starts, see :func:`~dplusplus.cli.app.require_extras`); 3 goal unreachable;
4 step limit; 5 stuck (a local method such as APF gave up in a local minimum or an
oscillation); 6 link lost (``dpp drive``: no valid frame from the robot for
``--link-timeout`` seconds); 7 pose conflict (``dpp drive``: the robot reported a
pose off the host's map, or one its commands and the protocol cannot explain); 70 internal error (anything else, e.g. a planner bug such as
an illegal move; one line, set DPP_DEBUG=1 for the traceback); 130 interrupted (Ctrl-C or
SIGTERM: a run's result so far is still printed).

Size-like options (``--range``, ``--sensor-range``, ``--clearance``,
``--lookahead``) larger than the map can need are clipped to it (see
:mod:`dplusplus.sensing.extent`): a value beyond the map's diagonal sees or
blocks nothing more, and a lookahead beyond the map's number of cells
searches nothing more.

A thin shell: :mod:`~dplusplus.cli.args` holds the argument types and the one table of
defaults, :mod:`~dplusplus.cli.options` the options several commands share,
:mod:`~dplusplus.cli.app` the run with its outputs; each command (or family) is a module
with its ``add_parser(sub)`` and ``run(args)``, light at import: what a command runs is
imported when it runs.
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings
from typing import TYPE_CHECKING, TextIO

from ..errors import InputError
from ..extras import MissingExtraError
from .exits import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_LINK_LOST,
    EXIT_MISMATCH,
    EXIT_OK,
    EXIT_POSE_CONFLICT,
    EXIT_STEP_LIMIT,
    EXIT_STUCK,
    EXIT_TARGET_FAILED,
    EXIT_UNREACHABLE,
    NAV_EXIT,
    forget_caught_interrupt,
    terminate_as_interrupt,
)

if TYPE_CHECKING:
    import argparse
    from types import ModuleType

    from .args import (
        DEFAULTS,
        BadInput,
        cell,
        cycle_ms,
        int_at_least,
        int_in,
        nonneg_float,
        pos_float,
        size,
    )
    from .bench import BENCH_NEEDS, BENCH_SUITES

__all__ = [
    "BENCH_NEEDS",
    "BENCH_SUITES",
    "DEFAULTS",
    "EXIT_BAD_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_LINK_LOST",
    "EXIT_MISMATCH",
    "EXIT_OK",
    "EXIT_POSE_CONFLICT",
    "EXIT_STEP_LIMIT",
    "EXIT_STUCK",
    "EXIT_TARGET_FAILED",
    "EXIT_UNREACHABLE",
    "NAV_EXIT",
    "BadInput",
    "build_parser",
    "cell",
    "cycle_ms",
    "int_at_least",
    "int_in",
    "main",
    "nonneg_float",
    "pos_float",
    "size",
]

#: Commands that serve until stopped: they may run with the standard output closed.
SERVERS = ("monitor", "robot-sim")

#: The commands' modules, in the order ``dpp --help`` lists their commands.
_COMMANDS = ("plan", "navigate", "drive", "ros2", "monitor", "demo", "paper", "bench")

#: The names this package re-exports from its heavier modules, by module: imported on first
#: use, so that importing the package (and :func:`main` installing its signal handler) comes
#: before numpy and the map readers.
_EXPORTS = {
    **dict.fromkeys(
        (
            "DEFAULTS",
            "BadInput",
            "cell",
            "cycle_ms",
            "int_at_least",
            "int_in",
            "nonneg_float",
            "pos_float",
            "size",
        ),
        "args",
    ),
    "BENCH_NEEDS": "bench",
    "BENCH_SUITES": "bench",
    # the name of int_at_least before the command line was a package
    "_int_at_least": "args",
}


def __getattr__(name: str) -> object:
    """A re-exported name (:data:`_EXPORTS`), a command's module or ``COMMANDS``, on first use."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name.removeprefix("_"))
    elif name == "COMMANDS":
        value = _command_modules()
    elif name in (*_COMMANDS, "app", "args", "options"):
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, those loaded on first use (:func:`__getattr__`) included."""
    return sorted({*globals(), *_EXPORTS, "COMMANDS", *_COMMANDS, "app", "args", "options"})


def _command_modules() -> tuple[ModuleType, ...]:
    """The commands' modules (:data:`_COMMANDS`), imported."""
    return tuple(importlib.import_module(f".{name}", __name__) for name in _COMMANDS)


def build_parser() -> argparse.ArgumentParser:
    """``dpp``'s parser: ``--version`` and every command's subparser.

    Returns
    -------
    argparse.ArgumentParser
        A :class:`~dplusplus.cli.args.Parser`: a usage error raises
        :class:`~dplusplus.cli.args.BadInput` instead of exiting.
    """
    from .args import Parser, Version

    p = Parser(
        prog="dpp",
        description="D++ mobile-robot navigation toolkit. "
        "Cells are (x, y) = (column, row), 0-based, origin at the top-left.",
    )
    p.add_argument("--version", action=Version, help="print dpp's version and exit")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in _command_modules():
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run ``dpp`` with ``argv`` (default: the process's); returns the exit code.

    SIGTERM ends the command as Ctrl-C does (exit 130) from here on, before anything the
    command needs is imported: a command stopped while it starts (its imports, its
    kernels' compilation) is interrupted, not killed by the signal.  The result printed on
    the standard output is flushed here: a result that could not be written (a full disk,
    a closed pipe) is one line on stderr and exit 2, not a run that seems to have succeeded.
    """
    from ..interrupts import INTERRUPTS

    INTERRUPTS.clear()  # an earlier run in this process (a test, a caller) says nothing of this one
    with terminate_as_interrupt():
        try:
            code = _main(argv)
            from ..outputs import OutputError, finish_stdout

            try:
                finish_stdout()
            except OutputError as e:
                print(f"dpp: error: {e}", file=sys.stderr)
                code = EXIT_BAD_INPUT
        except KeyboardInterrupt:  # after the command's own handling: its result being flushed
            print("dpp: interrupted", file=sys.stderr)
            code = EXIT_INTERRUPTED
    if INTERRUPTS or code == EXIT_INTERRUPTED:
        forget_caught_interrupt()
    return code


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """The package's own warnings (a recording that was cut off) as one line on stderr."""
    from ..outputs import CutOffWarning

    if issubclass(category, CutOffWarning):
        print(f"dpp: warning: {message}", file=sys.stderr)
        return
    _show_warning(message, category, filename, lineno, file, line)


_show_warning = warnings.showwarning


def _require_extras(a: argparse.Namespace) -> None:
    """:func:`~dplusplus.cli.app.require_extras`, imported when a command runs."""
    from .app import require_extras

    require_extras(a)


def _main(argv: list[str] | None) -> int:
    args = None
    try:
        # inside the try: an interrupt during these imports may reach here as an ImportError
        # (numpy's C core turns one into its own), which INTERRUPTS then names "interrupted"
        from .._numba_cache import announcing
        from ..outputs import check_stdout
        from .args import attach_negative_cells

        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser().parse_args(attach_negative_cells(argv))
        _require_extras(args)
        if args.command not in SERVERS:  # a command whose result would be lost: refused now
            check_stdout()
        with announcing(), warnings.catch_warnings():  # a kernel's compilation says so, once
            warnings.showwarning = _one_line_warning
            code: int = args.func(args)
            return code
    except (InputError, MissingExtraError) as e:  # BadInput and MapError are InputErrors
        print(f"dpp: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # e.g. an output path that cannot be written
        print(f"dpp: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("dpp: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:
        from ..extras import explain
        from ..interrupts import INTERRUPTS

        if INTERRUPTS:  # the interrupt came through a library as its own error
            print("dpp: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED

        # An extra's (or a dependency's) package imported where no check came first.
        missing = explain(e, str(getattr(args, "command", "dpp"))) if isinstance(e, ImportError) else None
        if missing is not None:
            print(f"dpp: error: {missing}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if os.environ.get("DPP_DEBUG"):
            raise
        from ..simulation.navigate import IllegalMoveError

        kind = "planner bug" if isinstance(e, IllegalMoveError) else type(e).__name__
        print(f"dpp: internal error ({kind}): {e}", file=sys.stderr)
        return EXIT_INTERNAL
