"""The return codes of the planners' compiled kernels: one set for all of them.

Plain module-level ints, so that ``@njit`` code reads them as compile-time
constants; :func:`to_status` turns a code into the
:class:`~dplusplus.planners.base.Status` of the cycle's
:class:`~dplusplus.planners.base.Decision`.

numba keys its on-disk cache on the file of each kernel, not on the globals it
reads: a change of a value here needs the kernels' cache cleared.
"""

from __future__ import annotations

from .base import Status

MOVE = 0
UNREACHABLE = 1
STUCK = 2
# Not an answer: the kernel changed nothing, and the caller grows its
# workspace and calls it again.
NEED_CAPACITY = 3

_STATUS = (Status.MOVE, Status.UNREACHABLE, Status.STUCK)


def to_status(code: int) -> Status:
    """The decision status a kernel's return code stands for.

    Raises
    ------
    RuntimeError
        For a code that is no decision (``NEED_CAPACITY``, or no code at all):
        the caller has a bug.
    """
    if 0 <= code < len(_STATUS):
        return _STATUS[code]
    raise RuntimeError(f"kernel return code {code!r} is not a decision")
