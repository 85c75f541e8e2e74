"""A run as the monitor's JSON messages, and the running picture they add up to.

Every source of the monitor (its own demo simulation, ``dpp navigate
--monitor``, ``dpp drive --monitor``, a replayed recording) speaks the same
three messages, which the page draws:

* ``run``: a run begins: the map's size, the true map (a simulation) or
  ``null`` (a robot: only its knowledge is known), start, goal, planner, R,
  and which page commands the source obeys (``controls``).
* ``frame``: one cycle (see :class:`~dplusplus.navigation.frames.Frame`): the
  knowledge cells and OLD cells changed since the previous frame, the robot,
  its heading, the path, the window, SELECT, the waypoint, the IR beams, the
  moving objects and the side panel's figures.
* ``world``: the true map or the goal changed between cycles (a click).

:class:`FrameEncoder` turns a simulator's frames into these messages;
:class:`RunPicture` applies them, so that a page that connects late is sent
the whole picture at once (:meth:`RunPicture.snapshot`).  Neither needs the
monitor's web packages.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..navigation.control import Command, SetGoal, SetObstacle
from ..world.grid import UNKNOWN

if TYPE_CHECKING:
    from ..navigation.control import SimView
    from ..navigation.frames import Frame

Message = dict[str, Any]


def _rows(state: np.ndarray) -> list[str]:
    """A map as one string of cell digits (0 free, 1 blocked, 2 unknown) per row."""
    return ["".join(map(str, row)) for row in state.tolist()]


def _cells(a: np.ndarray | None) -> list[list[int]] | None:
    return None if a is None else np.asarray(a, dtype=np.int64).tolist()


class FrameEncoder:
    """Builds the ``run``, ``frame`` and ``world`` messages of one simulator.

    Parameters
    ----------
    controls : sequence of str
        The page commands the source obeys (sent in the ``run`` message).
    truth : bool
        Send the true map (a simulation); ``False`` for a robot, whose world
        the host only knows through its knowledge.
    """

    def __init__(self, controls: tuple[str, ...] = (), truth: bool = True) -> None:
        self.controls = tuple(controls)
        self.truth = truth
        self._truth: np.ndarray | None = None
        self._old: np.ndarray | None = None
        self._compute: list[float] = []

    def run_message(self, sim: SimView, mode: str, speed: float | None = None) -> Message:
        """The ``run`` message (call it before the first frame); ``speed``: cycles per second shown."""
        planner = sim.planner
        state = sim.true_state() if self.truth else None
        self._truth = state.copy() if state is not None else None
        self._old = None
        self._compute = []
        return {
            "type": "run",
            "mode": mode,
            "width": sim.grid.width,
            "height": sim.grid.height,
            "name": sim.grid.name,
            "truth": _rows(self._truth) if self._truth is not None else None,
            "start": list(sim.start),
            "goal": list(sim.goal),
            "planner": planner.name,
            "range": int(planner.detective_range),
            "connectivity": int(sim.connectivity),
            "controls": list(self.controls),
            "speed": speed,
        }

    def _truth_changes(self, sim: SimView) -> list[list[int]]:
        if self._truth is None:
            return []
        now = sim.true_state()
        if now is None:
            return []
        ys, xs = np.nonzero(now != self._truth)
        self._truth = now.copy()
        cells: list[list[int]] = np.column_stack([xs, ys, now[ys, xs]]).astype(np.int64).tolist()
        return cells

    def world_message(self, sim: SimView) -> Message:
        """The ``world`` message after a change between cycles (an obstacle, the goal)."""
        return {
            "type": "world",
            "truth": self._truth_changes(sim),
            "goal": list(sim.goal),
            "status": "running" if sim.status is None else str(sim.status),
        }

    def frame_message(self, sim: SimView, frame: Frame) -> Message:
        """The ``frame`` message of one :class:`~dplusplus.navigation.frames.Frame`."""
        old = sim.planner.old_mask if frame.index > 0 else None
        old_reset, old_cells = False, None
        if old is not None:
            if self._old is not None and old.shape == self._old.shape:
                fresh = old & ~self._old
                old_reset = bool((self._old & ~old).any())  # the planner was reset
                ys, xs = np.nonzero(old if old_reset else fresh)
            else:
                old_reset = True
                ys, xs = np.nonzero(old)
            old_cells = np.column_stack([xs, ys]).tolist()
            self._old = old.copy()
        if frame.compute_s is not None:
            self._compute.append(frame.compute_s)
        c = np.asarray(self._compute)
        d = frame.decision
        link = sim.link_stats() if sim.link_stats is not None else None
        changed = frame.changed
        if frame.index == 0:  # frame 0 carries no changes: the knowledge so far, whole
            ys, xs = np.nonzero(sim.knowledge.state != UNKNOWN)
            changed = np.column_stack([xs, ys, sim.knowledge.state[ys, xs]])
        return {
            "type": "frame",
            "index": frame.index,
            "t": frame.t,
            "status": frame.status,
            "robot": list(frame.robot),
            "heading": frame.heading_deg,
            "goal": list(frame.goal),
            "changed": changed.tolist(),
            "truth": self._truth_changes(sim),
            "old": old_cells,
            "old_reset": old_reset,
            "path": _cells(frame.path),
            "window": list(frame.window) if frame.window else None,
            "select": _cells(frame.select),
            "waypoint": list(d.waypoint) if d is not None and d.waypoint is not None else None,
            "beams": [list(b) for b in frame.beams],
            "objects": [list(o) for o in frame.objects],
            "steps": frame.steps,
            "length": frame.length,
            "compute": {
                "last": frame.compute_s,
                "median": float(np.median(c)) if c.size else None,
                "p99": float(np.percentile(c, 99)) if c.size else None,
            },
            "closed": d.closed if d is not None else None,
            "range_used": d.range_used if d is not None else None,
            "link": link,
        }


def edit_of(cmd: Message) -> Command:
    """A page's ``obstacle`` (a toggle, or ``blocked`` as given) or ``goal`` command as the
    run's :data:`~dplusplus.navigation.control.Command`, for its control queue.

    Raises
    ------
    KeyError, TypeError, ValueError
        For a message without a cell of two values.
    """
    x, y = cmd["cell"]
    if cmd["type"] == "goal":
        return SetGoal((x, y))
    blocked = cmd.get("blocked")
    return SetObstacle((x, y), None if blocked is None else bool(blocked))


class RunPicture:
    """The whole picture of the current run, from its messages (for late pages)."""

    def __init__(self) -> None:
        self.run: Message | None = None
        self.knowledge: np.ndarray | None = None
        self.truth: np.ndarray | None = None
        self.old: np.ndarray | None = None
        self.trail: list[list[int]] = []
        self.last: Message | None = None
        self.frames = 0

    @property
    def size(self) -> tuple[int, int] | None:
        """(width, height) of the current run's map, or ``None`` before a run."""
        return None if self.run is None else (int(self.run["width"]), int(self.run["height"]))

    def apply(self, msg: Message) -> None:
        """Take one ``run``, ``frame`` or ``world`` message into the picture."""
        kind = msg.get("type")
        if kind == "run":
            w, h = int(msg["width"]), int(msg["height"])
            self.run = dict(msg)
            self.knowledge = np.full((h, w), UNKNOWN, dtype=np.uint8)
            self.truth = (
                np.array([[int(ch) for ch in row] for row in msg["truth"]], dtype=np.uint8)
                if msg.get("truth") is not None
                else None
            )
            self.old = np.zeros((h, w), dtype=bool)
            self.trail, self.last, self.frames = [list(msg["start"])], None, 0
            return
        if self.run is None or self.knowledge is None or self.old is None:
            return
        if kind == "world" or kind == "frame":
            for x, y, v in msg.get("truth") or []:
                if self.truth is not None:
                    self.truth[y, x] = v
            if msg.get("goal") is not None:
                self.run["goal"] = list(msg["goal"])
        if kind != "frame":
            return
        for x, y, v in msg.get("changed") or []:
            self.knowledge[y, x] = v
        if msg.get("old") is not None:
            if msg.get("old_reset"):
                self.old[:] = False
            for x, y in msg["old"]:
                self.old[y, x] = True
        if msg.get("robot") and self.trail[-1] != list(msg["robot"]):
            self.trail.append(list(msg["robot"]))
        self.last = msg
        self.frames += 1

    def snapshot(self) -> list[Message]:
        """Messages that draw the picture so far on a fresh page."""
        if self.run is None or self.knowledge is None or self.old is None:
            return []
        run = dict(self.run)
        if self.truth is not None:
            run["truth"] = _rows(self.truth)
        out: list[Message] = [run]
        if self.last is not None:
            ys, xs = np.nonzero(self.knowledge != UNKNOWN)
            oy, ox = np.nonzero(self.old)
            frame = dict(self.last)
            frame.update(
                changed=np.column_stack([xs, ys, self.knowledge[ys, xs]]).tolist(),
                truth=[],
                old=np.column_stack([ox, oy]).tolist(),
                old_reset=True,
                trail=self.trail,
            )
            out.append(frame)
        return out


__all__ = ["FrameEncoder", "Message", "RunPicture", "edit_of"]
