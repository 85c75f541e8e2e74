"""Importing MuJoCo: the one place that does it, with the extra named when it is missing."""

from __future__ import annotations

import os
from types import ModuleType

from ..errors import InputError

#: What a user without MuJoCo is told.
INSTALL = "pip install 'dplusplus[physics]'"


def load_mujoco() -> ModuleType:
    """The ``mujoco`` module, imported for offscreen use.

    ``MUJOCO_GL`` is set to ``egl`` (Mesa's software renderer works without a
    display) unless the user chose a backend: MuJoCo reads it when it is
    first imported.

    Raises
    ------
    InputError
        When MuJoCo is not installed (one line naming the extra).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError:
        raise InputError(f"the physics body needs MuJoCo: {INSTALL}") from None
    return mujoco
