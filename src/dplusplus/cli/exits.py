"""The ``dpp`` exit codes, and the handler of the signals that stop a command from outside
(:mod:`dplusplus.interrupts`, re-exported).

Light at import (the standard library only): :func:`dplusplus.cli.main` installs the
handler before it imports anything a command needs, so that a SIGTERM while the command
starts (its imports, its kernels' compilation) ends it as Ctrl-C would, exit 130, and
not killed by the signal.  :mod:`dplusplus.cli.app` re-exports the exit codes, the
handler and :data:`INTERRUPTS`.
"""

from __future__ import annotations

from ..interrupts import INTERRUPTS as INTERRUPTS
from ..interrupts import forget_caught_interrupt as forget_caught_interrupt
from ..interrupts import terminate_as_interrupt as terminate_as_interrupt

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
