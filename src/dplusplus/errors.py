"""The one error type that means "the user gave bad input".

The CLI maps :class:`InputError` (and its subclass
:class:`~dplusplus.world.grid.MapError`) to exit code 2 with a one-line message;
any other exception is an internal error (exit 70).  Validation code raises it;
it is a :class:`ValueError`, so callers that catch ``ValueError`` keep working.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from the user: a malformed file, an off-map cell, a bad option value."""
