"""Stops from outside, Ctrl-C and SIGTERM, as :class:`KeyboardInterrupt`, and the stop a
library lost.

Light at import (the standard library only), at the bottom of the package's layers: the
command line installs the handler (:func:`terminate_as_interrupt`) before it imports anything
a command needs, and the navigation loop asks :func:`raise_unanswered` once a cycle.  A
:class:`KeyboardInterrupt` raised inside a ctypes callback (llvmlite's, while numba compiles
or loads a kernel) is reported by CPython and ignored: without that question the run would
go on to its end as if never stopped.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    from types import FrameType

#: The signals that stopped the run (:func:`terminate_as_interrupt`): a library that turns
#: the interrupt into an error of its own (numba's kernel loading: RuntimeError) still ends
#: the command "interrupted".
INTERRUPTS: list[int] = []


_unanswered: list[int] = []  # the signals raised since a stop last answered one


def _terminate(signum: int, frame: FrameType | None) -> NoReturn:
    INTERRUPTS.append(signum)
    _unanswered.append(signum)
    raise KeyboardInterrupt


def _quiet_when_lost(previous: Callable[[Any], object], unraisable: Any) -> None:
    """``sys.unraisablehook``: a stop's interrupt lost in a callback is raised again by
    :func:`raise_unanswered`, not printed as a traceback; anything else as before."""
    if issubclass(unraisable.exc_type, KeyboardInterrupt) and _unanswered:
        return
    previous(unraisable)


def answered() -> None:
    """The run stopped on the interrupt: :func:`raise_unanswered` has nothing left to raise."""
    _unanswered.clear()


def pending() -> bool:
    """Whether a stop came that no one has answered (:func:`answered`): an error raised
    meanwhile may be the interrupt, turned by a library into its own (numba's kernel
    loading raises RuntimeError)."""
    return bool(_unanswered)


def raise_unanswered() -> None:
    """Raise :class:`KeyboardInterrupt` again for a stop no one answered.

    Called where a run can stop (the navigation loop, once a cycle; a server before it
    serves): a signal whose :class:`KeyboardInterrupt` was lost (raised inside a ctypes
    callback) still ends the run, at most a cycle late.

    Raises
    ------
    KeyboardInterrupt
        If a signal came since :func:`answered` was last called, or since the outermost
        :func:`terminate_as_interrupt` began.
    """
    if _unanswered:
        raise KeyboardInterrupt


def forget_caught_interrupt() -> None:
    """Let a process run by ``python -m`` end with its exit code after a caught interrupt.

    CPython records a :class:`KeyboardInterrupt` that leaves code run from a string (``exec``
    or ``eval`` of source, as ``namedtuple``, ``dataclasses`` and numba do at import), even
    when a caller catches it, and ``python -m`` then ends the process by SIGINT (-2) instead
    of with its exit code; the record is cleared when the next string is run, so one is.
    """
    exec("")


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM ends a run as Ctrl-C does (:class:`KeyboardInterrupt`): the loop stops the
    robot and the run's outputs are still written.

    Both signals append their number to :data:`INTERRUPTS` and raise
    :class:`KeyboardInterrupt`; one lost in a callback is not printed, and
    :func:`raise_unanswered` raises it again.  Off the main thread (where no handler can
    be installed) nothing changes.

    Yields
    ------
    None
        While the block runs; the handlers before are put back after it.
    """
    try:
        previous = {sig: signal.signal(sig, _terminate) for sig in (signal.SIGTERM, signal.SIGINT)}
    except ValueError:  # not the main thread (a run started from a library's thread)
        yield
        return
    outermost = not any(h is _terminate for h in previous.values())
    hook = sys.unraisablehook
    if outermost:
        sys.unraisablehook = functools.partial(_quiet_when_lost, hook)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if outermost:  # the command is over
            sys.unraisablehook = hook
            _unanswered.clear()


__all__ = [
    "INTERRUPTS",
    "answered",
    "forget_caught_interrupt",
    "pending",
    "raise_unanswered",
    "terminate_as_interrupt",
]
