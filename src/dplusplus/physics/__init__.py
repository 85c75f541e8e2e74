"""The paper's robot as a MuJoCo body (optional extra ``[physics]``).

:class:`PhysicsBody` implements the firmware's
:class:`~dplusplus.robot.firmware.Chassis` interface, so that
:class:`~dplusplus.robot.firmware.Firmware` (``dpp robot-sim --body
physics``) drives it as it drives the grid body: the plant (MuJoCo's model and
data) behind the motion layer of :mod:`dplusplus.robot.control` (plain Python),
set up by a :class:`BodyConfig`, its run kept in a :class:`Recording` for
:mod:`dplusplus.physics.render`.  See ``docs/physics.md``.

Importing this package imports MuJoCo; without it a
:class:`~dplusplus.extras.MissingExtraError` names the extra to install.
"""

from __future__ import annotations

from .body import BodyConfig, PhysicsBody
from .recording import Recording

__all__ = ["BodyConfig", "PhysicsBody", "Recording"]
