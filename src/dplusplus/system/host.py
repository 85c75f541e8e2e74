"""``dpp drive``: the host's side of the paper's system (Fig. 19).

The host knows the map's size only.  :class:`Host` is the robot over the
link as a :class:`~dplusplus.navigation.body.Body` of the one navigation
loop (:class:`~dplusplus.navigation.loop.Navigation`), which decides as for
``dpp navigate`` (the same navigator, clearance layer and ends) on a map of
the given size that it never looks into: the host has no true map.  The
host opens the session (HELLO: a robot speaking another protocol version is
refused); each cycle it takes the newest REPORT and adds its ranges as
evidence to an occupancy grid (:class:`~dplusplus.sensing.occupancy.OccupancyGrid`),
whose thresholded cells are its knowledge (with noise-free readings the cells
the simulator's ``ir`` sensor writes), and it sends a decided move's diffdrive
actions one command at a time, each acknowledged and followed by the REPORT
that shows it done.

Two things differ from ``dpp navigate --robot diffdrive``, because a host
cannot know what a simulator knows: it does not feel a cell it has not seen
before turning towards it (the robot's own sensors, and its refusal of a
FORWARD into a blocked cell, tell it after the turn); and its pose is the
robot's, taken from every REPORT, so a motion the robot aborted (its
watchdog) is simply not in the trajectory.

The robot's account is the truth, and it is checked: a FORWARD its body
could not complete comes back ``bumped`` (the REPORT's ``last_status``), and
a REPORT whose pose is off the host's map, or is neither where the command
takes the robot nor (for a motion the robot aborted, state ``stopped``) where
it was, ends the run with status ``pose_conflict`` (exit 7) instead of a
success that the robot's map does not have.  The run ends ``reached`` only
when the robot's own pose is the goal.

The link is lost when a request of the host's (its HELLO, a command, a
keep-alive PING) has waited ``link_timeout`` seconds unanswered, or no valid
frame has arrived for as long: the run ends with status ``link_lost`` (exit 6)
and the robot's last known pose.  REPORTs that still arrive on a line that
fails one way, and the host's own frames on an echoing line, answer nothing.  A shorter outage is ridden out: the pending command is resent
until its ACK (or a REPORT naming it) arrives, and the host carries on from
the newest REPORT, so no command is lost or executed twice.

The host follows the events its link's :meth:`~dplusplus.link.transport.Driver.step`
returns (:class:`~dplusplus.link.arq.HelloReceived`,
:class:`~dplusplus.link.arq.ReportReceived`, :class:`~dplusplus.link.arq.CommandDone`);
the link's ``log`` of settled commands is only the result's ``commands`` record.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import serial

from ..errors import InputError
from ..link.arq import CommandDone, Event, HelloReceived, HostLink, ReportReceived
from ..link.messages import AckStatus, Cmd, Op, Report, RobotHello, RobotState
from ..link.signing import Signer
from ..link.transport import Driver, SerialStream, Stream, open_port
from ..navigation.body import Account, BodyReport, Outcome, Pose, Sensed, check_move
from ..navigation.frames import Observer
from ..navigation.loop import (
    DEFAULT_CYCLE_S,
    DEFAULT_GIVE_WAY,
    DEFAULT_PATIENCE,
    Navigation,
    check_run_options,
)
from ..navigation.navigator import Navigator
from ..navigation.result import NavResult
from ..planners.base import Cell, Planner, Status
from ..planners.warmup import warm_up
from ..robot.firmware import RANGE_RESOLUTION_CM, decode_ranges
from ..sensing.clearance import Clearance
from ..sensing.ir import IRBeam, IRSensor
from ..sensing.knowledge import Knowledge
from ..sensing.occupancy import HIT_CM, OccupancyGrid
from ..simulation.navigate import prepare_run, starting_knowledge
from ..world.grid import BLOCKED, Grid
from ..world.motion import DiffDrive, check_heading

#: The status of a run whose link was lost (exit 6): ``Status.LINK_LOST``.
LINK_LOST = Status.LINK_LOST
#: Seconds between the host's keep-alive PINGs while no command is pending.
KEEPALIVE_S = 0.2
#: How long the host waits for the ACK of its final STOP before it closes the port.
STOP_WAIT_S = 1.0

_OPS = {"forward": Op.FORWARD, "left": Op.LEFT, "right": Op.RIGHT}


class LinkLost(Exception):
    """No valid frame for the link timeout."""


#: What ``dpp drive`` returns: the one result type, with its link part.
DriveResult = NavResult


def beams_of(hello: RobotHello) -> list[IRBeam]:
    """The robot's rangers, as the IR sensor model's beams (cm), each with the Sharp part its
    HELLO names (a ranger it does not name: the part whose window is nearest)."""
    if not hello.sensors:
        raise InputError("the robot reports no rangers: nothing to navigate by")
    return [
        IRBeam(float(s.angle_deg), s.min_mm / 10.0, s.max_mm / 10.0, f"ranger{k}", model=s.model.part)
        for k, s in enumerate(hello.sensors)
    ]


def off_the_map(
    sensor: IRSensor,
    here: Cell,
    heading_deg: float,
    readings: list[float],
    size: tuple[int, int],
    tolerance_cm: float,
) -> list[float]:
    """Readings that ended beyond the map's edge read as "nothing on the map".

    A robot in a room sees the room's walls round the map: a beam that ends
    past the edge (``tolerance_cm`` included) crossed every cell of the map
    on its way free, so it is recorded as a beam that saw nothing (``inf``).
    Without this, a hit at the edge next to a lattice corner would be blamed
    on the one cell of the corner that lies on the map.
    """
    w, h = size
    cx, cy = here[0] + 0.5, here[1] + 0.5
    out = list(readings)
    for i, (beam, d) in enumerate(zip(sensor.beams, readings)):
        if not math.isfinite(d):
            continue
        a = math.radians(heading_deg + beam.angle_deg)
        reach = (d + tolerance_cm) / sensor.cell_cm
        ex, ey = cx + reach * math.cos(a), cy - reach * math.sin(a)
        if not (0.0 <= ex <= w and 0.0 <= ey <= h):
            out[i] = math.inf
    return out


class Host:
    """The robot over the link, as a body of the navigation loop: one ``dpp drive`` run.

    Parameters
    ----------
    stream : Stream
        The line to the robot.
    size : (width, height)
        The map's size in cells.
    start, goal : (x, y)
        Where the robot is and where it goes.
    heading : str
        Its heading at the start (``N``, ``E``, ``S``, ``W``).
    planner : Planner
        Any navigation planner with connectivity 4.
    clearance : float
        As for ``dpp navigate``.
    baud : int
        Line speed (sets the retransmission timeout).
    link_timeout : float
        Seconds a request of the host's may wait unanswered (or the line stay
        silent) before the link is lost.
    max_steps : int, optional
        As for ``dpp navigate``.
    clock : callable
        The host's clock (``time.monotonic``; a simulated clock for a robot in process).
    knowledge : Grid, optional
        Starting knowledge (what an earlier run learnt), as for ``dpp navigate``.
    expect_objects : bool
        Moving objects may be about: a planner that finds no way is not believed
        at once, the robot waits (``patience`` waits of ``wait_s`` in a row).
    patience : int
        As for ``dpp navigate``.
    give_way : int
        As for ``dpp navigate``: waits in a row at one cell after which the robot steps
        back the way it came (one cell further each round), and forward again after as
        many (0: never); only with ``expect_objects``.
    wait_s : float
        How long one wait lasts, s.
    range_tolerance_cm : float
        An expert's override: how far a reading may be from the cell entry it
        names, cm, when that is more than the occupancy grid's own hit region
        (:data:`~dplusplus.sensing.occupancy.HIT_CM`, 5 cm, which covers the
        firmware's ADC and a robot on wheels off its cell's centre); a smaller
        value changes nothing.
    observe : callable, optional
        Called once the session is open and after each command the robot
        settled (a simulator samples the body's true pose there).
    observers : sequence of callables, optional
        As for :func:`~dplusplus.simulation.navigate.navigate`: called with a
        :class:`~dplusplus.navigation.frames.Frame` after every cycle.
    truth : Grid, optional
        The robot's true map when it is known (a simulated body), for observers.
    body_collisions : callable, optional
        For a body simulated in process, which knows what it hit: returns its
        (robot-caused, object-caused) collision counts (``None`` for one it does not
        count), which the result gives instead of the host's own count (the bumps
        it was told of).
    body_report : callable, optional
        For a body simulated in process: what it knows of the run (its true poses,
        pose errors, contacts), the result's ``body``.
    poses : callable, optional
        For a body simulated in process that knows the robot's true pose beside the
        robot's own estimate: returns both in cells (:meth:`poses`, which observers show).
    signer : Signer, optional
        Sign the link's frames and refuse unsigned ones (:mod:`~dplusplus.link.signing`).
    """

    def __init__(
        self,
        stream: Stream,
        size: tuple[int, int],
        start: Cell,
        goal: Cell,
        heading: str,
        planner: Planner,
        *,
        clearance: float = 0.0,
        baud: int = 9600,
        link_timeout: float = 5.0,
        max_steps: int | None = None,
        clock: Callable[[], float] = time.monotonic,
        knowledge: Grid | None = None,
        expect_objects: bool = False,
        patience: int = DEFAULT_PATIENCE,
        give_way: int = DEFAULT_GIVE_WAY,
        wait_s: float = DEFAULT_CYCLE_S,
        range_tolerance_cm: float = RANGE_RESOLUTION_CM,
        observe: Callable[[], None] | None = None,
        observers: Sequence[Observer] = (),
        truth: Grid | None = None,
        body_collisions: Callable[[], tuple[int | None, int | None]] | None = None,
        body_report: Callable[[], BodyReport] | None = None,
        signer: Signer | None = None,
        poses: Callable[[], tuple[Pose, Pose] | None] | None = None,
    ) -> None:
        check_heading(heading)
        if not (link_timeout > 0 and math.isfinite(link_timeout)):
            raise InputError(f"link timeout must be a finite number of seconds > 0, got {link_timeout!r}")
        self.grid = Grid.empty(*size)
        self.grid.check_cell(start, "start")
        self.grid.check_cell(goal, "goal")
        self.size, self.start, self.goal, self.heading = size, start, goal, heading
        self.planner, self.clearance, self.max_steps = planner, clearance, max_steps
        self.link_timeout, self.clock = link_timeout, clock
        self.observers = list(observers)
        self.knowledge, self.expect_objects, self.patience = knowledge, expect_objects, patience
        self.wait_s, self.observe = wait_s, observe
        self.give_way = give_way
        self._truth = truth  # the robot's true map when known (a simulated body), for observers
        self.body_collisions, self.body_report = body_collisions, body_report
        self._poses = poses
        if not (range_tolerance_cm >= 0 and math.isfinite(range_tolerance_cm)):
            raise InputError(
                f"range tolerance must be a finite number of cm >= 0, got {range_tolerance_cm!r}"
            )
        self.range_tolerance_cm = max(float(range_tolerance_cm), RANGE_RESOLUTION_CM)
        #: The evidence the readings gave, cell by cell; the knowledge holds its thresholds.
        self.occupancy = OccupancyGrid(*size, hit_cm=max(self.range_tolerance_cm, HIT_CM))
        self.link = HostLink(baud, keepalive=KEEPALIVE_S, signer=signer)
        self.driver = Driver(self.link, stream, clock=clock)
        #: The body's state for the loop: its motion model (the heading the robot
        #: reports), its sensor (the rangers its HELLO describes) and its cell.
        self.motion = DiffDrive(heading=heading, wait_s=wait_s)
        self.sensor: IRSensor = IRSensor(cell_cm=30.0)
        self.here: Cell = start
        #: What the link's events told so far: the robot's HELLO, its newest REPORT and the
        #: last command settled.
        self.hello: RobotHello | None = None
        self.report: Report | None = None
        self.settled: CommandDone | None = None
        #: Why the robot's account and the host's disagree (the run ended ``pose_conflict``).
        self.conflict: str | None = None
        #: When the host gave the link up (None: it did not).
        self.gave_up_at: float | None = None
        self._t0 = clock()
        self._opened_at = self._t0  # when the session was opened (its first HELLO)

    # -- the link ------------------------------------------------------------------
    def _take(self, events: list[Event]) -> None:
        """What the link's events say: the robot's HELLO, a newer REPORT, a command settled."""
        for event in events:
            if isinstance(event, ReportReceived):
                self.report = event.report
            elif isinstance(event, CommandDone):
                self.settled = event
            elif isinstance(event, HelloReceived):
                assert isinstance(event.hello, RobotHello)
                self.hello = event.hello

    def _wait(self, done: Callable[[], bool]) -> None:
        """Step the link until ``done()``; :class:`LinkLost` once a request of ours (a HELLO,
        a CMD, a keep-alive PING) has waited ``link_timeout`` unanswered, or no valid frame
        came for as long."""
        while not done():
            try:
                self._take(self.driver.step(0.01))
            except (OSError, serial.SerialException):
                self.gave_up_at = self.clock()
                raise LinkLost from None  # the port or socket went away
            now = self.clock()
            if self.link.unanswered(now) >= self.link_timeout or self.link.silence(now) >= self.link_timeout:
                self.gave_up_at = now
                raise LinkLost

    def _settled(self, seq: int) -> bool:
        """Whether command ``seq`` is settled (its :class:`CommandDone` arrived)."""
        return self.settled is not None and self.settled.seq == seq

    def _flush(self) -> None:
        try:
            self.driver.flush()
        except (OSError, serial.SerialException):
            self.gave_up_at = self.clock()
            raise LinkLost from None

    def connect(self) -> RobotHello:
        """HELLO until the robot answers, then its first REPORT."""
        self.hello = None
        self._opened_at = self.clock()
        self.link.hello(self._opened_at)
        self._flush()
        self._wait(lambda: self.hello is not None)
        hello = self.hello
        assert hello is not None
        self._wait(lambda: self.report is not None)
        return hello

    def command(self, op: Op) -> tuple[AckStatus, Report]:
        """Send one command; wait for its verdict and, if it runs, the REPORT that shows it done."""
        self.settled = None
        seq = self.link.send_command(Cmd(op, 1), self.clock())
        self._flush()
        self._wait(lambda: self._settled(seq))
        assert self.settled is not None
        status = self.settled.status
        if status == AckStatus.OK:
            self._wait(
                lambda: (
                    self.report is not None
                    and self.report.last_cmd_seq == seq
                    and self.report.state in (RobotState.IDLE, RobotState.STOPPED)
                )
            )
            assert self.report is not None
            if self.report.last_status != AckStatus.OK:
                # accepted, then the body could not do it (a bump): the REPORT has the last word
                status = self.report.last_status
        assert self.report is not None
        return status, self.report

    def _pause(self, seconds: float) -> None:
        """Let ``seconds`` pass on the host's clock, the link served meanwhile."""
        end = self.clock() + seconds
        self._wait(lambda: self.clock() >= end)

    def stop(self) -> None:
        """Best effort: STOP, and wait a little for its ACK.

        A command still awaiting its ACK (a run interrupted just after sending it)
        is let settle first, for at most :data:`STOP_WAIT_S`: the robot takes
        commands in order, so a STOP sent past it would be dropped as out of turn.
        """
        if self.hello is None:
            return
        try:
            end = self.clock() + STOP_WAIT_S
            while self.link.pending is not None and self.clock() < end:
                self._settle_only()
            if self.link.pending is not None:
                return
            self.settled = None
            seq = self.link.send_command(Cmd(Op.STOP, 0), self.clock())
            self.driver.flush()
            end = self.clock() + STOP_WAIT_S
            while self.clock() < end and not self._settled(seq):
                self._settle_only()
        except (OSError, serial.SerialException):
            return

    def _settle_only(self) -> None:
        """Step the link, taking only commands' verdicts: the result's ``robot`` stays the
        REPORT the run ended on."""
        self._take([e for e in self.driver.step(0.01) if isinstance(e, CommandDone)])

    # -- the body of the navigation loop ----------------------------------------------
    @property
    def truth(self) -> Grid | None:
        """The robot's true map when the body is simulated, for observers; else None."""
        return self._truth

    def true_state(self) -> np.ndarray | None:
        """The true map's cells when known, else None."""
        return None if self._truth is None else self._truth.state

    def objects(self) -> tuple[Cell, ...]:
        """No moving objects: the host knows of none over the link."""
        return ()

    def begin(self) -> Status | None:
        """Open the session: the robot's HELLO names its rangers; it must stand where told."""
        try:
            hello = self.connect()
        except LinkLost:
            return Status.LINK_LOST
        self.sensor = IRSensor(beams_of(hello), cell_cm=hello.cell_mm / 10.0)
        report = self.report
        assert report is not None
        if (report.x, report.y) != tuple(self.start) or report.heading.name != self.heading:
            raise InputError(
                f"the robot reports it is at ({report.x}, {report.y}) facing "
                f"{report.heading.name}, not at {tuple(self.start)} facing "
                f"{self.heading}"
            )
        if self.observe is not None:
            self.observe()
        return None

    def finish(self) -> None:
        """The run ended by itself: STOP the robot."""
        self.stop()

    def _pose_conflict(self, report: Report, allowed: Sequence[tuple[Cell, str]], after: str) -> str | None:
        """Why ``report``'s pose cannot be believed (``None``: it can).

        A pose off the host's map, or not one of ``allowed`` (cell, heading)
        poses the command ``after`` and the protocol explain.
        """
        cell, heading = (int(report.x), int(report.y)), report.heading.name
        w, h = self.size
        if not (0 <= cell[0] < w and 0 <= cell[1] < h):
            return f"the robot reports {cell} facing {heading} {after}, off the {w}x{h} map"
        if (cell, heading) in allowed:
            return None
        want = " or ".join(f"{c} facing {hd}" for c, hd in allowed)
        return f"the robot reports {cell} facing {heading} {after}, not {want}"

    def _resync(self, report: Report) -> None:
        """The robot's pose is the truth: take it from its newest REPORT."""
        self.here = (int(report.x), int(report.y))
        self.motion.heading = report.heading.name

    def _record(self, knowledge: Knowledge, report: Report, t: float) -> np.ndarray:
        """The REPORT's range readings, added to the occupancy grid at the robot's pose; the
        cells whose thresholded state changed are written into ``knowledge``."""
        heading = self.motion.heading_deg
        readings = off_the_map(
            self.sensor,
            self.here,
            heading,
            decode_ranges(report.ranges, len(self.sensor.beams)),
            self.size,
            self.occupancy.hit_cm,
        )
        return self.occupancy.record(knowledge, self.sensor, self.here[0], self.here[1], heading, readings, t)

    def _felt(self, knowledge: Knowledge, cell: Cell, t: float) -> np.ndarray:
        """The robot refused or bumped into ``cell``: strong evidence that it is taken."""
        self.occupancy.take(knowledge)
        xs, ys = np.array([cell[0]]), np.array([cell[1]])
        return knowledge.record(xs, ys, self.occupancy.bump(xs, ys), t)

    def sense(self, knowledge: Knowledge, t: float) -> Sensed:
        """The newest REPORT: the robot's pose, and its ranges written into ``knowledge``.

        A pose off the map is not taken (nor its ranges): the next move or wait
        ends the run ``pose_conflict``.
        """
        report = self.report
        assert report is not None
        w, h = self.size
        if self.conflict is None and not (0 <= report.x < w and 0 <= report.y < h):
            where = f"({report.x}, {report.y}) facing {report.heading.name}"
            self.conflict = f"the robot reports {where}, off the {w}x{h} map"
        if self.conflict is not None:
            return Sensed(self.here, np.empty((0, 2), dtype=np.int64))
        self._resync(report)
        return Sensed(self.here, self._record(knowledge, report, t))

    def execute(self, move: Cell, knowledge: Knowledge, t: float) -> Outcome:
        """Send the move's diffdrive actions one command at a time.

        The robot may refuse a FORWARD (its own sensor finds the cell taken) or
        bump (before it starts, or its body could not complete it): the cell is
        learnt BLOCKED and the loop plans again.  A motion it aborted (its
        watchdog) leaves the pose it reports, and the loop plans again from
        there.  Any other pose (off the map, moved on a refusal, a jump) ends
        the run ``pose_conflict``.
        """
        if self.conflict is not None:
            return Outcome(cell=self.here, end=Status.POSE_CONFLICT)
        check_move(self.grid.state, self.here, move, self.motion.connectivity)  # geometry only
        motion = self.motion
        actions: list[str] = []
        learnt: list[np.ndarray] = []
        elapsed, bumps = 0.0, 0

        def outcome(end: Status | None = None) -> Outcome:
            return Outcome(
                cell=self.here,
                actions=tuple(actions),
                elapsed_s=elapsed,
                learnt=tuple(learnt),
                collisions=bumps,
                end=end,
            )

        for action in motion.actions_to(self.here, move):
            if motion.guarded(action) and knowledge.state[move[1], move[0]] == BLOCKED:
                break
            t0 = self.clock()
            before = (self.here, motion.heading)
            try:
                status, report = self.command(_OPS[action])
            except LinkLost:
                return outcome(Status.LINK_LOST)
            if self.observe is not None:
                self.observe()
            after = f"after {action} from {before[0]} facing {before[1]} ({status.name.lower()})"
            if status in (AckStatus.REFUSED, AckStatus.BUMPED):
                # not done: the robot must be where it was
                self.conflict = self._pose_conflict(report, [before], after)
                if self.conflict is not None:
                    return outcome(Status.POSE_CONFLICT)
                # the robot's own sensor says the cell is taken: plan again knowing it
                bumps += int(status == AckStatus.BUMPED)
                learnt.append(self._felt(knowledge, move, t + elapsed))
                break
            if status == AckStatus.CONFLICT:
                # the robot had consumed this seq for another command: it did something
                # the host never sent, so its account cannot be followed
                assert self.settled is not None
                self.conflict = (
                    f"the robot took command seq {self.settled.seq} as another command "
                    f"({action} from {before[0]} facing {before[1]} not executed)"
                )
                return outcome(Status.POSE_CONFLICT)
            if status != AckStatus.OK:  # the emergency stop is latched
                return outcome(Status.STUCK)
            expected = (motion.apply(action, self.here, move), motion.heading)
            elapsed += self.clock() - t0
            # done, or aborted (stopped) where it was or (past half the motion) where it went
            allowed = [expected] + ([before] if report.state == RobotState.STOPPED else [])
            self.conflict = self._pose_conflict(report, allowed, after)
            if self.conflict is not None:
                motion.heading = before[1]
                return outcome(Status.POSE_CONFLICT)
            self._resync(report)
            if (self.here, motion.heading) != expected:
                break  # aborted (its watchdog): plan again
            actions.append(action)
            if motion.turns(action):
                learnt.append(self._record(knowledge, report, t + elapsed))
        return outcome()

    def wait(self, t: float) -> Outcome:
        """Stand still for one wait while the line stays alive."""
        if self.conflict is not None:
            return Outcome(cell=self.here, end=Status.POSE_CONFLICT)
        seconds = self.motion.duration("wait")
        try:
            self._pause(seconds)
        except LinkLost:
            return Outcome(cell=self.here, actions=("wait",), elapsed_s=seconds, end=Status.LINK_LOST)
        return Outcome(cell=self.here, actions=("wait",), elapsed_s=seconds)

    def evidence(self) -> np.ndarray:
        """The occupancy grid's log-odds (:class:`~dplusplus.navigation.body.HasEvidence`),
        as a read-only view: observers read it, only the readings write it."""
        view = self.occupancy.log_odds.view()
        view.flags.writeable = False
        return view

    def poses(self) -> tuple[Pose, Pose] | None:
        """The robot's true pose and its estimate, in cells
        (:class:`~dplusplus.navigation.body.KnowsPose`), when the body simulated in process
        tells them; ``None`` for a robot over a line (only its own estimate is known)."""
        return None if self._poses is None else self._poses()

    def doubt(self, knowledge: Knowledge, t: float) -> np.ndarray:
        """The occupancy grid's weakly seen walls, forgotten once before the run would end
        ``unreachable`` (:meth:`~dplusplus.sensing.occupancy.OccupancyGrid.doubt`)."""
        return self.occupancy.doubt(knowledge, t)

    def account(self) -> Account:
        """The link's counters, the robot's last REPORT, every command settled."""
        now = self.clock()
        link = self.link.stats_at(now).as_dict()
        link["wall_s"] = round(now - self._t0, 6)
        answered = self.link.answered_at
        # liveness: how long since the robot last answered a request of ours, and (a lost
        # link) how long after that answer the host gave up
        link["last_ack_age_s"] = None if answered is None else round(now - answered, 6)
        link["unanswered_s"] = round(self.link.unanswered(now), 6)
        link["gave_up_after_s"] = (
            None
            if self.gave_up_at is None
            else round(self.gave_up_at - (answered if answered is not None else self._opened_at), 6)
        )
        rep = self.report
        robot = (
            None
            if rep is None
            else {
                "cell": [rep.x, rep.y],
                "heading": rep.heading.name,
                "state": rep.state.name.lower(),
                "last_cmd_seq": rep.last_cmd_seq,
                "age_s": round(now - (self.link.latest_report_at or now), 6),
            }
        )
        # the link's record of every settled command (the control flow above follows its events)
        commands = [(seq, cmd.op.name, cmd.count, st.name.lower()) for seq, cmd, st in self.link.log]
        collisions, objects = self.body_collisions() if self.body_collisions is not None else (None, None)
        return Account(
            collisions=collisions,
            object_collisions=objects,
            link=link,
            robot=robot,
            commands=commands,
            body=self.body_report() if self.body_report is not None else None,
        )

    # -- the run ------------------------------------------------------------------
    def _prepare(self, sim: Navigation) -> None:
        """Warm the run's code, the occupancy grid's kernel too, before the session opens:
        compiling it at the first REPORT would stall the link."""
        prepare_run(sim)
        warm_up(again=True, sensors=["occupancy"])

    def run(self) -> NavResult:
        """Drive to the goal (or to an end); the link is closed by the caller."""
        w, h = self.size
        check_run_options(patience=self.patience, clearance=self.clearance, max_steps=self.max_steps)
        layer = Clearance(self.clearance, w, h) if self.clearance > 0 else None
        belief = starting_knowledge(self.knowledge, w, h) if self.knowledge is not None else Knowledge(w, h)
        max_steps = 4 * w * h if self.max_steps is None else self.max_steps
        navigator = Navigator(
            self.planner,
            belief,
            self.goal,
            self.start,
            layer=layer,
            decides=self.start != self.goal and max_steps > 0,
        )
        # The set-up (and its warm-up, which may compile) comes before the session
        # opens, so that it never counts as the link's silence.
        loop = Navigation(
            navigator,
            self,
            self.grid,
            self.start,
            max_steps=max_steps,
            patience=self.patience,
            give_way=self.give_way,
            expect_objects=self.expect_objects,
            observers=self.observers,
            link_stats=lambda: self.link.stats_at(self.clock()).as_dict(),
            before_clock=self._prepare,  # warm code for the first move, the host's start-up
        )
        return loop.run(progress=False)


def drive(
    port: str,
    size: tuple[int, int],
    start: Cell,
    goal: Cell,
    heading: str,
    planner: Planner,
    *,
    clearance: float = 0.0,
    baud: int = 9600,
    link_timeout: float = 5.0,
    max_steps: int | None = None,
    knowledge: Grid | None = None,
    range_tolerance_cm: float = RANGE_RESOLUTION_CM,
    observers: Sequence[Observer] = (),
    on_conflict: Callable[[str], None] | None = None,
    signer: Signer | None = None,
) -> NavResult:
    """Open ``port`` and run a :class:`Host` over it; the port is closed afterwards.

    ``knowledge``, ``range_tolerance_cm`` and ``observers`` are as for :class:`Host`;
    ``signer`` signs the link (:mod:`~dplusplus.link.signing`); ``on_conflict`` is called with the one-line reason of a run that ended
    ``pose_conflict`` (:attr:`Host.conflict`).
    """
    grid = Grid.empty(*size)  # a bad size is refused before the port is opened
    grid.check_cell(start, "start")
    grid.check_cell(goal, "goal")
    if knowledge is not None:
        starting_knowledge(knowledge, *size)  # a wrong size too
    serial_port = open_port(port, baud)
    try:
        host = Host(
            SerialStream(serial_port),
            size,
            start,
            goal,
            heading,
            planner,
            clearance=clearance,
            baud=baud,
            link_timeout=link_timeout,
            max_steps=max_steps,
            knowledge=knowledge,
            range_tolerance_cm=range_tolerance_cm,
            observers=observers,
            signer=signer,
        )
        result = host.run()
    finally:
        serial_port.close()
    if result.status == Status.POSE_CONFLICT and host.conflict is not None and on_conflict is not None:
        on_conflict(host.conflict)
    return result


__all__ = ["LINK_LOST", "DriveResult", "Host", "LinkLost", "beams_of", "drive", "off_the_map"]
