"""Hardware in the loop: ``dpp robot-sim MAP ... --firmware firmware/build/dpp_robot.elf``.

The firmware image runs in simavr's atmega1280 core (``firmware/build/dpp_harness``,
built by ``make -C firmware``).  This module is the rest of the robot:

* :class:`WheelBody` is the body: it integrates the wheel commands the harness
  reads back from the L298P's PWM and DIR pins (a first-order motor per wheel),
  so the encoders and the gyro follow real wheel motion; its rangers read the
  true map with :meth:`dplusplus.sensing.ir.IRSensor.measure` from the cell its
  centre is in and the nearest quarter heading (the grid's resolution, as for
  :class:`~dplusplus.robot.grid_body.GridBody`).  Driving into a blocked cell
  stalls it (a collision).  With ``--body physics`` the body is the MuJoCo robot
  instead (:class:`~dplusplus.physics.wheels.PhysicsWheels`): the same lines to the
  harness, the PWMs on its wheel motors, its joints, gyro and rangefinders read back.
* :class:`FirmwareBridge` stands where :class:`~dplusplus.robot.firmware.Firmware`
  stands in ``dpp robot-sim``: the host's bytes (through the fault layers) go to
  the harness's UART pseudo-terminal and the firmware's bytes come back; it reads
  the frames on the firmware's side of the faults, to log each command the
  firmware consumed and its REPORTs.

Simulated time advances in lockstep with the body (one line each way per step)
and never ahead of the wall clock, so the host's timers and the firmware's agree.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..link.arq import Event
from ..link.faults import FaultSpec
from ..link.framing import FrameDecoder
from ..link.messages import (
    Ack,
    AckStatus,
    Cmd,
    FrameError,
    Heading,
    LinkError,
    Op,
    Report,
    RobotState,
    decode,
)
from ..link.signing import Signer
from ..link.transport import check_baud
from ..robot.firmware import encode_ranges
from ..robot.harness_line import body_line
from ..sensing.ir import PAPER_BEAMS, IRSensor
from ..sensing.noise import SAMPLE_PERIOD_S, RangerNoise
from ..world.grid import BLOCKED, Grid
from ..world.motion import HEADING_DEG, check_heading
from .sim import RobotSim

#: The longest signing key the firmware's EEPROM holds (KEY_MAX of firmware/src/proto.h).
KEY_MAX_BYTES = 64
#: The firmware's refusal counters on a signed link, as the harness reads them (mod 256).
REFUSALS = ("unsigned", "bad_macs", "replays")

#: The harness binary beside a firmware image built by ``make -C firmware``.
HARNESS_NAME = "dpp_harness"
#: Time constant of the wheels' first-order response to PWM, s.
MOTOR_TAU_S = 0.05


def find_harness(firmware: str | os.PathLike[str]) -> Path:
    """The harness for ``firmware`` (beside it), or a one-line :class:`InputError`."""
    elf = Path(firmware)
    if not elf.is_file():
        raise InputError(f"--firmware: no such file {str(elf)!r} (build it: make -C firmware)")
    harness = elf.with_name(HARNESS_NAME)
    if not os.access(harness, os.X_OK):
        raise InputError(
            f"--firmware: no {HARNESS_NAME} beside {str(elf)!r} "
            "(make -C firmware builds both; it needs libsimavr-dev)"
        )
    return harness


def tools_missing() -> list[str]:
    """The programs building and running the firmware needs that this machine lacks."""
    need = ["avr-gcc", "avr-g++", "avr-size", "make", "gcc"]
    missing = [t for t in need if shutil.which(t) is None]
    if not Path("/usr/include/simavr/sim_avr.h").is_file():
        missing.append("libsimavr-dev")
    return missing


class WheelBody:
    """A differential-drive body on a grid, moved by wheel PWM.

    Parameters
    ----------
    grid : Grid
        The true map.
    x, y : int
        The start cell.
    heading : Heading
        The way it faces.
    ticks_per_cell, cell_mm, wheel_base_mm, full_speed : int
        The robot's geometry as the firmware's header gives it (the harness sends it):
        encoder ticks per cell, the cell's side, the wheel base, ticks/s at PWM 255.
    ranger_noise : RangerNoise, optional
        The rangers' noise profile (:mod:`dplusplus.sensing.noise`) without its ADC step:
        the harness turns the ranges into voltages and simavr's ADC quantises them.
        Each reading is held for the Sharp's measuring period.
    seed : int
        Seeds the rangers' noise.
    """

    def __init__(
        self,
        grid: Grid,
        x: int,
        y: int,
        heading: Heading,
        *,
        ticks_per_cell: int,
        cell_mm: int,
        wheel_base_mm: int,
        full_speed: int,
        ranger_noise: RangerNoise | None = None,
        seed: int = 0,
    ) -> None:
        grid.check_cell((x, y), "start")
        self.grid = grid
        self.cell_mm = cell_mm
        self.ticks_per_mm = ticks_per_cell / cell_mm
        self.wheel_base_mm = wheel_base_mm
        self.full_speed = full_speed
        self.px = (x + 0.5) * cell_mm  # mm, map frame (y down)
        self.py = (y + 0.5) * cell_mm
        self.theta = math.radians(HEADING_DEG[Heading(heading).name])  # CCW from east
        self.v = [0.0, 0.0]  # wheel speeds, ticks/s
        self.enc = [0.0, 0.0]
        self.omega = 0.0  # rad/s, CCW positive
        self.collisions = 0
        self._blocked = False
        noise = ranger_noise.without_adc() if ranger_noise is not None else None
        self.ir = IRSensor(PAPER_BEAMS, cell_cm=cell_mm / 10.0, seed=seed, ranger_noise=noise)
        self._noisy = noise is not None and not noise.is_none
        self._t = 0.0  # body time, s
        self._ranges: tuple[tuple[int, int, int, int], tuple[int, ...]] | None = None

    @property
    def cell(self) -> tuple[int, int]:
        """The cell the body's centre is in."""
        return int(self.px // self.cell_mm), int(self.py // self.cell_mm)

    @property
    def heading(self) -> Heading:
        """The nearest quarter heading."""
        quarter = round(math.degrees(self.theta) / 90.0) % 4  # 0 E, 1 N, 2 W, 3 S
        return (Heading.E, Heading.N, Heading.W, Heading.S)[quarter]

    def step(self, dt: float, pwm_left: int, pwm_right: int) -> None:
        """Advance ``dt`` seconds with these wheel commands (-255 .. 255)."""
        self._t += dt
        a = 1.0 - math.exp(-dt / MOTOR_TAU_S)
        for i, pwm in enumerate((pwm_left, pwm_right)):
            self.v[i] += (pwm / 255.0 * self.full_speed - self.v[i]) * a
        vl, vr = self.v
        speed = (vl + vr) / 2.0 / self.ticks_per_mm  # mm/s
        self.omega = (vr - vl) / self.ticks_per_mm / self.wheel_base_mm
        nx = self.px + speed * math.cos(self.theta) * dt
        ny = self.py - speed * math.sin(self.theta) * dt
        cx, cy = int(nx // self.cell_mm), int(ny // self.cell_mm)
        if not self.grid.in_bounds(cx, cy) or self.grid.state[cy, cx] == BLOCKED:
            if not self._blocked:
                self.collisions += 1  # it touches the wall: the wheels stall
            self._blocked = True
            self.v = [0.0, 0.0]
            self.omega = 0.0
            return
        self._blocked = False
        self.px, self.py = nx, ny
        self.theta += self.omega * dt
        self.enc[0] += vl * dt
        self.enc[1] += vr * dt

    def ranges_mm(self) -> tuple[int, ...]:
        """The rangers' readings from the body's cell and heading, mm; a noisy ranger's held for its measuring
        period."""
        x, y = self.cell
        h = self.heading
        # A noisy ranger gives a new reading once per measuring period (held in between).
        key = (x, y, int(h), int(self._t // SAMPLE_PERIOD_S) if self._noisy else 0)
        if self._ranges is None or self._ranges[0] != key:
            got = encode_ranges(self.ir.measure(self.grid, x, y, HEADING_DEG[h.name]))
            self._ranges = (key, got)
        return self._ranges[1]

    def line(self) -> str:
        """The harness's input line: encoders, gyro rate (cdeg/s), ranges (mm)."""
        return body_line(self.enc[0], self.enc[1], self.omega, self.ranges_mm())


def _body_factory(body: str, seed: int, ranger_noise: RangerNoise | None = None) -> Callable[..., Any]:
    """The wheel-level body class for ``--body`` (``physics``: the MuJoCo robot)."""
    if body == "physics":
        from ..physics.wheels import PhysicsWheels

        return lambda *a, **k: PhysicsWheels(*a, seed=seed, ranger_noise=ranger_noise, **k)
    return lambda *a, **k: WheelBody(*a, seed=seed, ranger_noise=ranger_noise, **k)


class Harness:
    """The ``dpp_harness`` child process and the body thread that serves it.

    ``body`` is ``grid`` (:class:`WheelBody`) or ``physics``
    (:class:`~dplusplus.physics.wheels.PhysicsWheels`, the MuJoCo robot); both take the
    same geometry from the harness and speak the same lines to it.
    """

    def __init__(
        self,
        elf: str | os.PathLike[str],
        grid: Grid,
        start: tuple[int, int],
        heading: Heading,
        body: str = "grid",
        seed: int = 0,
        ranger_noise: RangerNoise | None = None,
        key: bytes | None = None,
    ) -> None:
        if body not in ("grid", "physics"):
            raise InputError(f"body must be grid or physics, got {body!r}")
        make_body = _body_factory(body, seed, ranger_noise)  # imports MuJoCo before a child is started
        harness = find_harness(elf)
        self.proc = subprocess.Popen(
            [
                str(harness),
                str(elf),
                "--start",
                f"{start[0]},{start[1]},{int(heading)}",
                # provisioned into the EEPROM, as an owner writes a real robot's key
                *(["--key", key.hex()] if key is not None else []),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        assert self.proc.stdout is not None and self.proc.stdin is not None
        first = self.proc.stdout.readline().split()
        geom = self.proc.stdout.readline().split()
        if len(first) != 2 or first[0] != "pty" or len(geom) != 7 or geom[0] != "geom":
            err = self.proc.stderr.read() if self.proc.stderr else ""
            self.proc.kill()
            raise InputError(f"--firmware: the harness did not start: {err.strip()[:200]}")
        self.pty_path = first[1]
        ticks, cell_mm, base, full, step_us, watchdog_ms = (int(v) for v in geom[1:])
        self.step_s = step_us / 1e6
        self.watchdog_s = watchdog_ms / 1000.0
        try:
            self.body = make_body(
                grid,
                start[0],
                start[1],
                heading,
                ticks_per_cell=ticks,
                cell_mm=cell_mm,
                wheel_base_mm=base,
                full_speed=full,
            )
        except Exception:
            self.proc.kill()
            self.proc.wait(timeout=5)
            raise
        self.sim_time = 0.0
        self.pwm = (0, 0)
        self.max_silent_drive_s = 0.0  # longest the wheels ran with the UART silent
        self.longest_silence_s = 0.0
        self.silence_s = 0.0  # how long the UART has heard nothing, now
        self.refusals = dict.fromkeys(REFUSALS, 0)  # the firmware's own counters
        self.control_gap_max_s = 0.0  # the longest between two control steps (the probe pin)
        self.control_gap_end_s = 0.0  # the simulated time that gap ended
        self.body.ranges_mm()  # compile the ray kernels before the AVR runs
        self.started = time.monotonic()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        out, inp = self.proc.stdout, self.proc.stdin
        assert out is not None and inp is not None
        try:
            for text in out:
                parts = text.split()
                if len(parts) == 3 and parts[0] == "T":
                    with self._lock:
                        self.control_gap_max_s = int(parts[1]) / 1e6
                        self.control_gap_end_s = int(parts[2]) / 1e6
                    continue
                if len(parts) != 5 + len(REFUSALS) or parts[0] != "S":
                    continue
                t = int(parts[1]) / 1e6
                pl, pr, rx = int(parts[2]), int(parts[3]), int(parts[4])
                with self._lock:
                    self.sim_time, self.pwm = t, (pl, pr)
                    self.refusals = dict(zip(REFUSALS, map(int, parts[5:]), strict=True))
                    silence = t - rx / 1e6 if rx >= 0 else t
                    self.silence_s = silence
                    self.longest_silence_s = max(self.longest_silence_s, silence)
                    if pl or pr:
                        self.max_silent_drive_s = max(self.max_silent_drive_s, silence)
                    self.body.step(self.step_s, pl, pr)
                    line = self.body.line()
                inp.write(line)
                inp.flush()
        except (OSError, ValueError):
            pass  # the harness has gone

    def stats(self) -> dict[str, Any]:
        """The harness's figures: simulated and wall time, the wheels' PWM now, the longest silences, refusals by kind."""
        with self._lock:
            wall = time.monotonic() - self.started
            return {
                "sim_time_s": round(self.sim_time, 3),
                "wall_s": round(wall, 3),
                "pwm": list(self.pwm),
                "max_silent_drive_s": round(self.max_silent_drive_s, 3),
                "longest_silence_s": round(self.longest_silence_s, 3),
                "refused": dict(self.refusals),
                "control_gap_max_ms": round(self.control_gap_max_s * 1e3, 3),
                "control_gap_end_s": round(self.control_gap_end_s, 3),
            }

    def close(self) -> None:
        """Stop the harness process (terminated, killed after 5 s) and close its pipes."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            try:
                if f is not None:
                    f.close()
            except OSError:
                pass


class FirmwareBridge:
    """The firmware in simavr as ``dpp robot-sim``'s endpoint (receive/poll/data_to_send).

    Attributes
    ----------
    log : list of (int, Cmd, AckStatus)
        Every command the firmware consumed (its ACKs other than busy, once per seq).
    stop_received : bool
        Whether the firmware has accepted a STOP.
    watchdog_stops : int
        How often the firmware reported itself stopped without a STOP.
    """

    def __init__(self, harness: Harness, key: bytes | None = None) -> None:
        self.harness = harness
        # each direction checked as its receiver checks it, so a refused frame is not logged
        self._to_check = Signer(key) if key is not None else None
        self._from_check = Signer(key) if key is not None else None
        self.fd = os.open(harness.pty_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self._out = bytearray()
        self._to_fw = FrameDecoder()
        self._from_fw = FrameDecoder()
        self._cmds: dict[int, Cmd] = {}
        self.log: list[tuple[int, Cmd, AckStatus]] = []
        self.report: Report | None = None
        self.stop_received = False
        self.watchdog_stops = 0
        self.frames_to_firmware = 0
        self.frames_from_firmware = 0

    def receive(self, data: bytes, now: float) -> list[Event]:
        """Pass the host's bytes to the firmware's UART, noting each command frame in them by sequence.

        Returns
        -------
        list of Event
            Always empty: the firmware answers through :meth:`data_to_send`.
        """
        for frame in self._to_fw.feed(data):
            self.frames_to_firmware += 1
            try:
                msg, seq, _ = decode(self._to_check.verify(frame) if self._to_check else frame)
            except (FrameError, LinkError):
                continue
            if isinstance(msg, Cmd):
                self._cmds[seq] = msg
        view = memoryview(bytes(data))
        while view:
            try:
                n = os.write(self.fd, view)
            except BlockingIOError:
                time.sleep(0.001)
                continue
            view = view[n:]
        return []

    def poll(self, now: float) -> list[Event]:
        """Read what the firmware has sent, queue it for the host, and follow its acks and reports.

        Returns
        -------
        list of Event
            Always empty: the bridge only relays.
        """
        while True:
            try:
                data = os.read(self.fd, 4096)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if not data:
                break
            self._out += data
            for frame in self._from_fw.feed(data):
                self._sniff(frame)
        return []

    def _sniff(self, frame: bytes) -> None:
        self.frames_from_firmware += 1
        try:
            msg, _, _ = decode(self._from_check.verify(frame) if self._from_check else frame)
        except (FrameError, LinkError):
            return
        if isinstance(msg, Ack) and msg.status != AckStatus.BUSY:
            if not self.log or self.log[-1][0] != msg.cmd_seq:
                cmd = self._cmds.get(msg.cmd_seq, Cmd(Op.STOP))
                self.log.append((msg.cmd_seq, cmd, msg.status))
                if cmd.op == Op.STOP:
                    self.stop_received = True
        elif isinstance(msg, Report):
            if self.log and self.log[-1][0] == msg.last_cmd_seq and self.log[-1][2] != msg.last_status:
                # the firmware amended the command it accepted (a FORWARD that stalled)
                self.log[-1] = (msg.last_cmd_seq, self.log[-1][1], msg.last_status)
            was = self.report.state if self.report is not None else None
            # stopped while the UART has been silent for the watchdog's time: the watchdog did it
            if (
                msg.state == RobotState.STOPPED
                and was not in (None, RobotState.STOPPED)
                and self.harness.silence_s >= 0.9 * self.harness.watchdog_s
            ):
                self.watchdog_stops += 1
            self.report = msg

    def data_to_send(self) -> bytes:
        """The firmware's bytes read since the last call, taken out of the queue."""
        out, self._out = bytes(self._out), bytearray()
        return out

    def next_deadline(self) -> float | None:
        """When to poll next: 5 ms from now, as the firmware runs on its own clock."""
        return time.monotonic() + 0.005

    def close(self) -> None:
        """Close the bridge's end of the UART, ignoring one already closed."""
        with contextlib.suppress(OSError):
            os.close(self.fd)


class HilSim(RobotSim):
    """``dpp robot-sim`` with the firmware image in simavr instead of the Python firmware.

    Parameters are those of :class:`~dplusplus.system.sim.RobotSim` plus ``firmware``,
    the ``.elf``; the motion durations and the watchdog are the firmware's own.  ``body``
    is ``grid`` (:class:`WheelBody`) or ``physics`` (the MuJoCo robot at wheel level; the
    summary then adds ``physics``, its report).
    ``ranger_noise`` acts without its ADC step: the firmware's own ADC quantises.
    ``key`` (16 to :data:`KEY_MAX_BYTES` bytes) is provisioned into the firmware's EEPROM
    and signs the link (docs/protocol.md 4.6); the summary's ``firmware.refused`` gives
    the firmware's refusal counters (mod 256).
    """

    def __init__(
        self,
        grid: Grid,
        start: tuple[int, int],
        heading: str,
        *,
        firmware: str,
        baud: int = 9600,
        faults: FaultSpec | None = None,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
        body: str = "grid",
        ranger_noise: RangerNoise | None = None,
        key: bytes | None = None,
    ) -> None:
        check_heading(heading)
        check_baud(baud)
        grid.check_cell(start, "start")
        self.harness = Harness(
            firmware,
            grid,
            start,
            Heading[heading],
            body=body,
            seed=seed,
            ranger_noise=ranger_noise,
            key=key,
        )
        self.firmware = FirmwareBridge(self.harness, key)  # type: ignore[assignment]
        self.elf = str(firmware)
        self.baud, self.clock = baud, clock
        self._lay_faults(faults or FaultSpec(), seed)

    def summary(self) -> dict[str, Any]:
        """The run's summary line, as :meth:`RobotSim.summary` gives it, plus the firmware's figures; closes
        the harness.

        Returns
        -------
        dict
            The commands' log, collisions, true pose and the firmware's estimate, state,
            watchdog stops, the frames each way, and the harness's figures.
        """
        br, body = self.firmware, self.harness.body
        assert isinstance(br, FirmwareBridge)
        rep = br.report
        stats = self.harness.stats()
        self.harness.close()
        br.close()
        return {
            "log": [[seq, cmd.op.name, cmd.count, status.name.lower()] for seq, cmd, status in br.log],
            "collisions": body.collisions,
            "pose": {"cell": list(body.cell), "heading": body.heading.name},
            "estimate": ({"cell": [rep.x, rep.y], "heading": rep.heading.name} if rep is not None else None),
            "state": rep.state.name.lower() if rep is not None else "idle",
            "watchdog_stops": br.watchdog_stops,
            "stop_received": br.stop_received,
            "link": {
                "frames_to_firmware": br.frames_to_firmware,
                "frames_from_firmware": br.frames_from_firmware,
            },
            "firmware": {"elf": self.elf, **stats},
            **({"physics": body.report()} if not isinstance(body, WheelBody) else {}),
        }


__all__ = [
    "KEY_MAX_BYTES",
    "REFUSALS",
    "FirmwareBridge",
    "Harness",
    "HilSim",
    "WheelBody",
    "find_harness",
    "tools_missing",
]
