"""The ``dpp`` exit codes, and SIGTERM as Ctrl-C: the one handler of the signals that stop
a command from outside.

Light at import (the standard library only): :func:`dplusplus.cli.main` installs the
handler before it imports anything a command needs, so that a SIGTERM while the command
starts (its imports, its kernels' compilation) ends it as Ctrl-C would, exit 130, and
not killed by the signal.  :mod:`dplusplus.cli.app` re-exports the exit codes, the
handler and :data:`INTERRUPTS`.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from types import FrameType

EXIT_OK = 0
EXIT_MISMATCH = 1
EXIT_BAD_INPUT = 2
EXIT_UNREACHABLE = 3
EXIT_STEP_LIMIT = 4
EXIT_STUCK = 5
EXIT_LINK_LOST = 6
EXIT_POSE_CONFLICT = 7
#: A run stopped from outside (Ctrl-C, SIGTERM): 128 + SIGINT, as shells report it.
EXIT_INTERRUPTED = 130
EXIT_INTERNAL = 70
#: ``dpp bench``: every suite ran, and at least one of their targets was missed.
EXIT_TARGET_FAILED = 1

NAV_EXIT = {
    "reached": EXIT_OK,
    "unreachable": EXIT_UNREACHABLE,
    "step_limit": EXIT_STEP_LIMIT,
    "stuck": EXIT_STUCK,
}
#: A run's status to its exit code (``drive`` adds the lost link and the robot's pose in
#: conflict; any run may be interrupted); anything else is a bug.
RUN_EXIT = {
    **NAV_EXIT,
    "link_lost": EXIT_LINK_LOST,
    "pose_conflict": EXIT_POSE_CONFLICT,
    "interrupted": EXIT_INTERRUPTED,
}
#: The signals that stopped the run (:func:`terminate_as_interrupt`): a library that turns
#: the interrupt into an error of its own (numba's kernel loading: RuntimeError) still ends
#: the command "interrupted".
INTERRUPTS: list[int] = []


def _terminate(signum: int, frame: FrameType | None) -> NoReturn:
    INTERRUPTS.append(signum)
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
    :class:`KeyboardInterrupt`; off the main thread (where no handler can be installed)
    nothing changes.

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
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
