"""The one error type that means "the user gave bad input".

The CLI maps :class:`InputError` (and its subclass
:class:`~dplusplus.world.grid.MapError`) to exit code 2 with a one-line message;
any other exception is an internal error (exit 70).  Validation code raises it;
it is a :class:`ValueError`, so callers that catch ``ValueError`` keep working.

:func:`quote` and :func:`shorten` keep what a message echoes of the input
short, so a message stays one readable line whatever the input.

:func:`parse_int` and :func:`parse_float` are the one reading of a number typed
by the user (a cell, a port, an option's value): plain decimal notation only.
Python's ``int`` and ``float`` also take ``1_0`` (ten), non-ASCII digits and
surrounding white space, so ``--start 1_0,2`` would silently be (10, 2).
"""

from __future__ import annotations

import numbers
import re
import reprlib
import sys
from typing import Any


class InputError(ValueError):
    """Bad input from the user: a malformed file, an off-map cell, a bad option value."""


#: At most this many characters of an offending value are quoted in an error.
QUOTE_CHARS: int = 60

_repr = reprlib.Repr()
_repr.maxstring = QUOTE_CHARS
_repr.maxother = QUOTE_CHARS
_repr.maxlevel = 3
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 6


def shorten(text: str, limit: int = QUOTE_CHARS) -> str:
    """``text`` on one line, cut to ``limit`` characters (``...`` marks a cut)."""
    cut = len(text) > 4 * limit
    text = " ".join(text[: 4 * limit].split())
    return text[:limit] + "..." if cut or len(text) > limit else text


def quote(value: Any) -> str:
    """``repr(value)`` cut to about :data:`QUOTE_CHARS` characters.

    Bounded in time as well as length, whatever the size of ``value``
    (strings are cut before ``repr`` is taken, containers are walked only a
    few items deep).
    """
    if isinstance(value, (str, bytes)):
        text = repr(value[:QUOTE_CHARS])
        return text + "..." if len(value) > QUOTE_CHARS else text
    text = _repr.repr(value)
    return text if len(text) <= 2 * QUOTE_CHARS else text[:QUOTE_CHARS] + "..."


_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)", re.IGNORECASE
)


def parse_int(text: str) -> int | None:
    """``text`` as an int if it is plain decimal digits (an optional sign first), else None."""
    return int(text) if _INT.fullmatch(text) else None


def parse_float(text: str) -> float | None:
    """``text`` as a float if it is a plain decimal number (``2``, ``-0.5``, ``1e9``), else None.

    Digit group underscores and non-ASCII digits are not numbers here.  ``nan`` and
    ``inf`` are (as for ``float``), so that a caller's own check of the range says what
    is wrong with them.
    """
    return float(text) if _FLOAT.fullmatch(text) else None


class InputTypeError(InputError, TypeError):
    """A value of the wrong type given to the API (a bool or a float where an integer is
    wanted, a string where a bool is): a :class:`TypeError`, as the API documents, and an
    :class:`InputError`, so the command line still prints it on one line with exit 2."""


def _is_int(value: object) -> bool:
    # numpy integers register as numbers.Integral (numpy's bool does not); Python's bool is
    # an int subclass, but not a count.
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_bool(value: object) -> bool:
    if isinstance(value, bool):
        return True
    numpy = sys.modules.get("numpy")  # a numpy bool exists only once numpy is loaded
    return numpy is not None and isinstance(value, numpy.bool_)


def check_int(value: object, name: str, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int if it is an integer (Python or numpy, not a bool) in ``[lo, hi]``.

    Raises
    ------
    InputTypeError
        If ``value`` is not an integer: a bool, a float (even ``2.0``), a string.
    InputError
        If it is below ``lo`` or above ``hi``.
    """
    if not _is_int(value):
        raise InputTypeError(f"{name} must be an integer, got {quote(value)} ({type(value).__name__})")
    v: int = int(value)  # type: ignore[call-overload]  # an Integral, checked above
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        bounds = f">= {lo:,}" if hi is None else f"from {lo:,} to {hi:,}" if lo is not None else f"<= {hi:,}"
        raise InputError(f"{name} must be an integer {bounds}, got {v:,}")
    return v


def check_bool(value: object, name: str) -> bool:
    """``value`` if it is a bool (Python's or numpy's), else :class:`InputTypeError`.

    A string such as ``"no"`` or a number is truthy or falsy by accident, not by intent.
    """
    if not _is_bool(value):
        raise InputTypeError(f"{name} must be True or False, got {quote(value)} ({type(value).__name__})")
    return bool(value)
