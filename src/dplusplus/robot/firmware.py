"""The robot's side of the link (its "firmware"), whatever its body.

:class:`Firmware` speaks the protocol of ``docs/protocol.md`` through a
:class:`~dplusplus.link.arq.RobotLink`: it executes each command once, keeps
its own estimate of its cell and heading from the motions it completed, sends
a REPORT whenever its state changes and every ``report_every`` seconds, and
keeps itself safe:

* FORWARD is refused (``refused``) when its short-range front sensor sees the
  next cell blocked, and answered ``bumped`` when something is nearer than
  that sensor's minimum range (the proximity flag);
* a FORWARD accepted (``ok``) whose encoders show less than half a cell of
  progress when the body is done (it met a wall, the map's edge or an object
  its sensors did not see) did not happen: its cell stays, and its REPORTs
  say ``bumped`` as the command's status from then on (the protocol's
  ``last_status``), so the host learns what the body really did;
* when no valid frame has arrived for ``watchdog`` seconds it stops (a motion
  under way is aborted) and reports state ``stopped``; the next command from
  the host starts it again.

The body is anything with the small :class:`Chassis` interface: the grid
simulation of :mod:`dplusplus.robot.grid_body`, or a physics body.  Like the
link's state machines the firmware never reads a clock: every call is given
``now``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from ..link.arq import Event, RobotLink
from ..link.messages import (
    NUM_RANGES,
    AckStatus,
    Cmd,
    Heading,
    Op,
    RangerModel,
    Report,
    RobotHello,
    RobotState,
    SensorSpec,
)
from ..link.signing import Signer

if TYPE_CHECKING:
    from ..sensing.ir import IRBeam

#: A range slot that saw nothing within the ranger's maximum range.
RANGE_NONE = 0
#: A range slot without a usable reading (something nearer than the ranger's
#: minimum range, where a Sharp sensor folds back, or a dropout).
RANGE_INVALID = 0xFFFF

#: How long after a command arrived or a motion ended the firmware waits before it takes a
#: cell its body re-localised to, s: the host checks the pose that closes a command, and sends
#: the actions of one move back to back.
FIX_DELAY_S = 0.1

#: Headings (dx, dy) on the map, y down, in :class:`Heading` order (clockwise from north).
STEP = ((0, -1), (1, 0), (0, 1), (-1, 0))


class Chassis(Protocol):
    """What the firmware needs of a robot body: its motions, rangers, encoders and gyro.

    A body executes one motion at a time: a quarter turn or one cell forward.
    """

    #: The side of a grid cell, mm.
    cell_mm: int

    @property
    def ticks_per_cell(self) -> int:
        """Encoder counts per wheel for one cell driven forward."""

    #: The rangers, in range-slot order.
    sensors: tuple[SensorSpec, ...]

    def start(self, op: Op, now: float) -> None:
        """Begin ``op`` (FORWARD, LEFT or RIGHT)."""

    def done(self, now: float) -> bool:
        """Whether the motion begun last has finished by ``now``; also called while the robot
        stands, so that a body with a world of its own lets that time pass there."""

    def halt(self, now: float) -> None:
        """Stop the motion under way at once (it does not complete)."""

    def ranges_mm(self) -> tuple[int, ...]:
        """The rangers' readings (mm, :data:`RANGE_NONE`, :data:`RANGE_INVALID`)."""

    def encoders(self) -> tuple[int, int]:
        """Left and right wheel encoder counts since power-up."""

    def yaw_cdeg(self) -> int:
        """Gyro yaw since power-up, hundredths of a degree, counter-clockwise positive."""


@runtime_checkable
class Reckons(Protocol):
    """A body whose motion layer keeps its own estimate of its pose (the physics body).

    Its FORWARD drives to the centre of the next cell *of that estimate*, so whether a
    FORWARD cut short got into the next cell is the estimate's to say: counting half a
    cell of progress from where the motion began is wrong when it began off its cell's
    centre (after an earlier FORWARD stopped early).
    """

    def estimated_cell(self) -> tuple[int, int]:
        """The cell ``(x, y)`` the body's own pose estimate is in."""
        ...


def encode_ranges(readings_cm: Sequence[float]) -> tuple[int, ...]:
    """Readings in cm (``inf``: no return, NaN: no reading) -> REPORT range slots (mm)."""
    out = []
    for d in readings_cm:
        if math.isnan(d):
            out.append(RANGE_INVALID)
        elif math.isinf(d):
            out.append(RANGE_NONE)
        else:
            out.append(min(max(1, round(d * 10.0)), RANGE_INVALID - 1))
    return tuple(out + [RANGE_NONE] * (NUM_RANGES - len(out)))


def decode_ranges(ranges_mm: Sequence[int], n: int) -> list[float]:
    """The first ``n`` REPORT range slots -> readings in cm, as :func:`encode_ranges` made them."""
    return [
        math.nan if r == RANGE_INVALID else math.inf if r == RANGE_NONE else r / 10.0 for r in ranges_mm[:n]
    ]


#: Half the wire's unit (1 mm): how far a decoded reading may be from the measured one, cm.
RANGE_RESOLUTION_CM = 0.05


def sensor_specs(beams: Sequence[IRBeam]) -> tuple[SensorSpec, ...]:
    """The rangers of ``beams`` as a ROBOT_HELLO describes them: mounting angle, window
    (mm) and the Sharp part each beam names (:attr:`~dplusplus.sensing.ir.IRBeam.model`)."""
    out = []
    for b in beams:
        lo, hi = round(b.min_cm * 10), round(b.max_cm * 10)
        out.append(SensorSpec(round(b.angle_deg), lo, hi, RangerModel.of_part(b.model)))
    return tuple(out)


def short_front(sensors: Sequence[SensorSpec]) -> int | None:
    """The slot of the short-range ranger looking straight ahead (None: there is none)."""
    ahead = [(s.max_mm, k) for k, s in enumerate(sensors) if s.angle_deg == 0]
    return min(ahead)[1] if ahead else None


@runtime_checkable
class Localises(Protocol):
    """A body that re-localises itself (the physics body): its estimate may move to another cell
    without a motion, after a shove."""

    def relocalised(self) -> tuple[int, int] | None:
        """The estimate's new cell when it moved since the last call, else None."""
        ...


#: The former name of :class:`Chassis` (the navigation loop's body is
#: :class:`dplusplus.navigation.body.Body`), kept for one release.
Body = Chassis


class Firmware:
    """The robot's protocol logic over a :class:`Chassis`.

    Parameters
    ----------
    body : Chassis
        The body it drives and reads.
    x, y : int
        The cell it starts in (its own estimate from then on).
    heading : Heading
        The way it faces.
    watchdog : float
        Stop after this many seconds without a valid frame.
    report_every : float
        Seconds between periodic REPORTs.

    Attributes
    ----------
    log : list of (int, Cmd, AckStatus)
        Every command it consumed, in order: what the host's log must equal.
    watchdog_stops : int
        How often the watchdog stopped it.
    stop_received : bool
        Whether the host has sent STOP.
    """

    def __init__(
        self,
        body: Chassis,
        x: int,
        y: int,
        heading: Heading,
        *,
        watchdog: float = 1.0,
        report_every: float = 0.25,
        signer: Signer | None = None,
    ) -> None:
        self.body = body
        self.x, self.y, self.heading = int(x), int(y), Heading(heading)
        self.watchdog = watchdog
        self.report_every = report_every
        self.state = RobotState.IDLE
        self.link = RobotLink(RobotHello(body.cell_mm, tuple(body.sensors)), self._on_command, signer=signer)
        self.log: list[tuple[int, Cmd, AckStatus]] = []
        self.watchdog_stops = 0
        self.stop_received = False
        self._front = short_front(body.sensors)
        self._motion: Op | None = None
        self._left = 0  # motions of the current command still to do
        self._enc0 = 0.0  # the encoders' mean when the motion under way began
        self._settled = 0.0  # when a command last arrived or a motion last ended
        self._now = 0.0
        self._next_report: float | None = None
        self._changed = False

    # -- what a driver calls (the same names as the link's state machines) ------
    def receive(self, data: bytes, now: float) -> list[Event]:
        """Bytes from the host at ``now``: commands are executed as they arrive."""
        self._now = now
        events = self.link.receive(data, now)
        self._flush_report(now)
        return events

    def poll(self, now: float) -> list[Event]:
        """Let time pass: finish motions, feed the watchdog, send due REPORTs."""
        self._now = now
        if self.link.silence(now) > self.watchdog and self.state != RobotState.STOPPED:
            if self._motion is not None:
                self.body.halt(now)
                self._motion, self._left = None, 0
            self.state = RobotState.STOPPED
            self.watchdog_stops += 1
            self._changed = True
        if self._motion is None:
            # a robot standing still lives on meanwhile: a simulated body's moving objects move
            # (and its rangers see them go) while it waits, not only once its next motion begins
            self.body.done(now)
        elif self.body.done(now):
            seq, cmd, _ = self.log[-1]
            self._settled = now
            made = self._complete(self._motion)
            self._left -= 1
            self._motion = None
            if not made:
                # the body did not get there: the host is told, and the rest of the command is dropped
                self._left = 0
                self._amend(seq, cmd, AckStatus.BUMPED)
                self.state = RobotState.IDLE
            elif self._left > 0:
                if not self._begin(Op(cmd.op), now):
                    self._amend(seq, cmd, AckStatus.REFUSED)
            else:
                self.state = RobotState.IDLE
            self._changed = True
        if self._motion is None and now - self._settled >= FIX_DELAY_S and isinstance(self.body, Localises):
            # the body's rangers placed it in another cell (a shove): that is where it is; not
            # in the REPORT that closes a command, whose pose the host checks against the command
            cell = self.body.relocalised()
            # a fix moves the estimate a cell at most: a cell further off is not this shove's
            if (
                cell is not None
                and cell != (self.x, self.y)
                and max(abs(cell[0] - self.x), abs(cell[1] - self.y)) <= 1
            ):
                self.x, self.y = cell
                self._changed = True
        self._flush_report(now)
        return []

    def data_to_send(self) -> bytes:
        """The link's bytes queued for the host, taken out of its queue."""
        return self.link.data_to_send()

    def next_deadline(self) -> float | None:
        """When :meth:`poll` next has something to do (``None`` before any time was seen)."""
        if not self.link.silence_started:
            return None  # asking the link now would start its clock at 0
        times = [self._next_report if self._next_report is not None else self._now]
        if self.state != RobotState.STOPPED:
            times.append(self._now + max(0.0, self.watchdog - self.link.silence(self._now)))
        if self._motion is not None:
            times.append(self._now + 0.005)  # a moving body is looked at often
        return min(times)

    # -- the robot's logic --------------------------------------------------------
    def report(self) -> Report:
        """The REPORT it would send now (its last-command fields are the link's)."""
        ranges = self.body.ranges_mm()
        left, right = self.body.encoders()
        proximity = self._front is not None and ranges[self._front] == RANGE_INVALID
        return Report(
            self.state,
            self.x,
            self.y,
            self.heading,
            left,
            right,
            self.body.yaw_cdeg(),
            encode_pad(ranges),
            proximity,
        )

    def _flush_report(self, now: float) -> None:
        if self._changed or self._next_report is None or now >= self._next_report:
            self.link.send_report(self.report())
            self._changed = False
            self._next_report = now + self.report_every

    def _on_command(self, cmd: Cmd, seq: int) -> AckStatus:
        now = self._now
        self._settled = now
        if cmd.op == Op.STOP:
            if self._motion is not None:
                self.body.halt(now)
            self._motion, self._left = None, 0
            self.state = RobotState.STOPPED
            self.stop_received = True
            status = AckStatus.OK
        elif self._motion is not None:
            return AckStatus.BUSY  # not consumed: the host sends it again
        elif cmd.count == 0:
            status = AckStatus.OK
        else:
            status = self._check(cmd.op)
            if status == AckStatus.OK:
                self._left = cmd.count
                # the cell was just found clear: a second, noisy look must not undo the ACK
                self._begin(cmd.op, now, checked=True)
        self.log.append((seq, cmd, status))
        self._changed = True
        return status

    def _amend(self, seq: int, cmd: Cmd, status: AckStatus) -> None:
        """Command ``seq`` turned out ``status``: the link's REPORTs and the log say so."""
        self.link.amend(seq, status)
        self.log[-1] = (seq, cmd, status)

    def _check(self, op: Op) -> AckStatus:
        """May ``op`` start?  FORWARD only with the next cell clear to the short-range sensor."""
        if op != Op.FORWARD or self._front is None:
            return AckStatus.OK
        r = self.body.ranges_mm()[self._front]
        if r == RANGE_INVALID:
            return AckStatus.BUMPED  # something nearer than the sensor can range
        if r != RANGE_NONE:
            return AckStatus.REFUSED  # within its range: the next cell is taken
        return AckStatus.OK

    def _begin(self, op: Op, now: float, *, checked: bool = False) -> bool:
        """Start ``op``; False when a FORWARD's next cell is taken (the command ends there).

        ``checked``: the sensor was read for this cell already (the command's first cell).
        """
        if op == Op.FORWARD and not checked and self._check(op) != AckStatus.OK:
            self._left = 0  # a later cell of a multi-cell FORWARD is taken
            self.state = RobotState.IDLE
            return False
        self._enc0 = self._mean_encoder()
        self.body.start(op, now)
        self._motion = op
        self.state = RobotState.MOVING if op == Op.FORWARD else RobotState.TURNING
        return True

    def _mean_encoder(self) -> float:
        left, right = self.body.encoders()
        return (left + right) / 2.0

    def _complete(self, op: Op) -> bool:
        """Dead reckoning: the cell and heading after a finished motion.

        Returns False for a FORWARD that did not get into the next cell: the robot
        is still in its cell, which the estimate keeps.  A body that keeps its own pose
        estimate (:class:`Reckons`) says where it is; for any other the encoders must show
        half a cell of progress.
        """
        if op == Op.FORWARD:
            dx, dy = STEP[self.heading]
            if isinstance(self.body, Reckons):
                if self.body.estimated_cell() != (self.x + dx, self.y + dy):
                    return False
            elif self._mean_encoder() - self._enc0 < self.body.ticks_per_cell / 2.0:
                return False
            self.x, self.y = self.x + dx, self.y + dy
        elif op == Op.LEFT:
            self.heading = Heading((self.heading - 1) % 4)
        elif op == Op.RIGHT:
            self.heading = Heading((self.heading + 1) % 4)
        return True


def encode_pad(ranges: Sequence[int]) -> tuple[int, ...]:
    """Range slots padded with :data:`RANGE_NONE` to the REPORT's six."""
    return tuple(ranges) + (RANGE_NONE,) * (NUM_RANGES - len(ranges))


__all__ = [
    "RANGE_INVALID",
    "RANGE_NONE",
    "RANGE_RESOLUTION_CM",
    "STEP",
    "Body",
    "Chassis",
    "Firmware",
    "Localises",
    "Reckons",
    "decode_ranges",
    "encode_ranges",
    "sensor_specs",
    "short_front",
]
