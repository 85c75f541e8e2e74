"""The command line's argument types, its one table of defaults, and its parser.

Light at import (argparse and the motion model's limit only): ``dpp --help`` and a
bad-input error load none of the planners' kernels.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from typing import Any, NoReturn, TypeAlias

from ..errors import InputError, parse_float, parse_int
from ..world.motion import MAX_ACTION_S

#: Every option's default, by name: the parsers take their defaults from here and the help
#: texts' "(default X)" are written from here (:func:`shown`).  ``navigate`` leaves the
#: options of :data:`SCENARIO_FILLED` unset, so that a ``--scenario`` can fill them first.
DEFAULTS: dict[str, Any] = {
    "threshold": 128,
    "connectivity": 8,
    "known_algo": "astar",
    "algo": "dpp",
    "tolerance": 0.01,
    "range": 10,
    "sensor": "window",
    "mark_old": "closed",
    "clearance": 0.0,
    "robot": "point",
    "cycle_ms": 20.0,
    "dynamic": 0,
    "dyn_speed": 10.0,
    "dyn_push": "wait",
    "seed": 0,
    "patience": 100,
    "give_way": 10,
    "baud": 9600,
    "link_timeout": 5.0,
    "range_tolerance": 0.05,
    "body": "grid",
    "turn_s": 0.5,
    "forward_s": 0.6,
    "watchdog": 1.0,
    "ranger_noise": "none",
    "host": "127.0.0.1",
    "monitor_port": 8765,
    "demo_out": "dpp-demo",
    "paper_out": "dpp-paper",
    "bench_out": "bench-results",
}
#: ``navigate``: a scenario's settings, then :data:`DEFAULTS`, fill these when not given.
SCENARIO_FILLED = (
    "range",
    "cycle_ms",
    "clearance",
    "robot",
    "sensor",
    "dyn_speed",
    "seed",
    "dynamic",
    "patience",
)


def shown(text: str) -> str:
    """A help text with its ``{name}`` fields (format specs allowed) filled from DEFAULTS."""
    return text.format_map(DEFAULTS)


def with_defaults(
    a: argparse.Namespace, given: dict[str, Any], names: tuple[str, ...] = SCENARIO_FILLED
) -> argparse.Namespace:
    """A copy of ``a`` in which each of ``names`` left unset on the command line has
    ``given``'s value, else its default."""
    filled = {name: given.get(name, DEFAULTS[name]) for name in names if getattr(a, name) is None}
    return argparse.Namespace(**{**vars(a), **filled})


class BadInput(InputError):
    """Raised for anything the user must fix on the command line; printed on one line, exit 2."""


class Parser(argparse.ArgumentParser):
    """``dpp``'s parser and its subcommands': a usage error is :class:`BadInput`.

    argparse would print the usage and exit 2 itself; raised instead, the error reaches
    :func:`dplusplus.cli.main`, which prints it on one line as every other bad input.
    """

    def error(self, message: str) -> NoReturn:  # one line, exit 2, as for every bad input
        """Raise ``message`` as :class:`BadInput`, prefixed by the subcommand's name if any."""
        # main() prints the one "dpp: error: " prefix; a subcommand's parser adds its name.
        command = self.prog.partition(" ")[2]
        raise BadInput(f"{command}: {message}" if command else message)


class Version(argparse.Action):
    """``dpp --version``: print ``dpp VERSION`` and exit 0.

    argparse's own version action takes the text when the parser is built; the installed
    distribution's metadata is read here only when the option is given, so that ``--help``
    and the input checks do not pay for it.
    """

    def __init__(self, option_strings: list[str], dest: str, help: str | None = None) -> None:  # noqa: A002
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, help=help)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> NoReturn:
        """Print the version on the standard output and end the parse (exit 0)."""
        from .. import __version__

        print(f"dpp {__version__}")
        parser.exit()


#: What each command's ``add_parser`` is given: ``dpp``'s subcommands (argparse's private class).
Subparsers: TypeAlias = "argparse._SubParsersAction[Parser]"


# -- argument types ----------------------------------------------------------
def cell(text: str) -> tuple[int, int]:
    """``X,Y``: two integers in plain decimal digits (:func:`~dplusplus.errors.parse_int`)."""
    parts = text.replace(" ", "").split(",")
    xy = [parse_int(p) for p in parts] if len(parts) == 2 else [None]
    if None in xy:
        raise argparse.ArgumentTypeError(f"expected X,Y (two integers), got {text!r}")
    x, y = xy
    assert x is not None and y is not None
    return x, y


def integer(text: str) -> int:
    """An integer in plain decimal digits (:func:`~dplusplus.errors.parse_int`)."""
    v = parse_int(text.strip())
    if v is None:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return v


def int_at_least(lo: int) -> Callable[[str], int]:
    """The argument type of an integer ``>= lo``.

    Parameters
    ----------
    lo : int
        The least value taken.

    Returns
    -------
    Callable[[str], int]
        The parser of one option's text; below ``lo`` or not an integer it raises
        :class:`argparse.ArgumentTypeError`.
    """

    def parse(text: str) -> int:
        v = integer(text)
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {v}")
        return v

    return parse


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """The argument type of an integer in ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : int
        The least and the largest value taken.

    Returns
    -------
    Callable[[str], int]
        The parser of one option's text; outside the range or not an integer it raises
        :class:`argparse.ArgumentTypeError`.
    """

    def parse(text: str) -> int:
        v = int_at_least(lo)(text)
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi}, got {v}")
        return v

    return parse


def nonneg_float(text: str) -> float:
    """A finite number ``>= 0`` in plain decimal (:func:`~dplusplus.errors.parse_float`);
    ``nan`` and ``inf`` are read and then refused by the range check."""
    v = parse_float(text.strip())
    if v is None:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}")
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def pos_float(text: str) -> float:
    """A finite number ``> 0``, as :func:`nonneg_float` checks it."""
    v = nonneg_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def cycle_ms(text: str) -> float:
    """``--cycle-ms``: milliseconds ``>= 0``, at most the motion model's longest action."""
    v = nonneg_float(text)
    if v > MAX_ACTION_S * 1000:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_ACTION_S * 1000:.0f} ms ({MAX_ACTION_S:g} s), got {text!r}"
        )
    return v


def ranger_noise(text: str) -> str:
    """A ``--ranger-noise`` PROFILE (``none``, ``sharp``, ``sharp:scale=2``, ...), checked; the
    command builds it (:func:`dplusplus.sensing.noise.parse_profile`)."""
    if text == "none":
        return text  # the default: nothing to check, numpy not loaded for it
    from ..sensing.noise import parse_profile

    try:
        parse_profile(text, label="profile")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def size(text: str) -> tuple[int, int]:
    """``WxH``: a map size, within the cell cap every grid keeps
    (:func:`~dplusplus.world.grid.check_size`)."""
    m = re.fullmatch(r"\s*([0-9]+)\s*[xX]\s*([0-9]+)\s*", text)
    if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
        raise argparse.ArgumentTypeError(f"expected WxH (two positive integers), got {text!r}")
    from ..world.grid import size_problem  # numpy: loaded only once a size is given

    w, h = int(m.group(1)), int(m.group(2))
    problem = size_problem(w, h)
    if problem is not None:
        raise argparse.ArgumentTypeError(problem)
    return w, h


#: Options whose value is a cell X,Y (their value may start with a minus sign).
CELL_OPTIONS = ("--start", "--goal")
_NEGATIVE_CELL = re.compile(r"^-\d")


def attach_negative_cells(argv: list[str]) -> list[str]:
    """``--start -1,0`` -> ``--start=-1,0``: argparse takes ``-1,0`` for an option,
    so a negative coordinate would never reach the cell check and its message."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in CELL_OPTIONS and i + 1 < len(argv) and _NEGATIVE_CELL.match(argv[i + 1]):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        if arg == "--":
            out.extend(argv[i:])
            break
        out.append(arg)
        i += 1
    return out
