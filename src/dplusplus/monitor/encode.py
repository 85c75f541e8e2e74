"""A run as the monitor's JSON messages, and the running picture they add up to.

Every source of the monitor (its own demo simulation, ``dpp navigate
--monitor``, ``dpp drive --monitor``, a replayed recording) speaks the same
four messages, which the page draws:

* ``run``: a run begins: the map's size, ``"truth": "tiles"`` (a simulation:
  the true map follows in ``tiles``) or ``null`` (a robot: only its knowledge
  is known), start, goal, planner, R, and which page commands the source
  obeys (``controls``).
* ``tiles``: a band of rows of one whole layer (``truth``, ``knowledge``,
  ``old`` or ``evidence``), one byte a cell, zlib-compressed and base64-encoded, so that no
  message of a map up to 4096 cells a side exceeds the 1 MiB WebSocket limit
  (:func:`~dplusplus.navigation.tiles.tile_messages`).  They carry the true map after ``run``, the
  knowledge at the start (and the host's occupancy evidence, when the body
  keeps it), and any change too large for a list of cells.
* ``frame``: one cycle (see :class:`~dplusplus.navigation.frames.Frame`): the
  knowledge cells and OLD cells changed since the previous frame, the robot,
  its heading, the path, the window, SELECT, the waypoint, the IR beams, the
  moving objects, the cells whose evidence level changed (or ``null``: the
  body keeps none), the robot's true pose and its own estimate in cells (or
  ``null``: the body does not know both) and the side panel's figures.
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
from ..navigation.tiles import (
    EVIDENCE_OFFSET,
    LAYERS,
    MAX_LIST_CELLS,
    TILE_CELLS,
    Message,
    decode_tile,
    evidence_tiles,
    tile_messages,
)
from ..world.grid import UNKNOWN

if TYPE_CHECKING:
    from ..navigation.control import SimView
    from ..navigation.frames import Frame


def _pose(p: tuple[float, float, float] | None) -> list[float] | None:
    """A pose in cells for a message: a tenth of a millimetre on 30 cm cells is plenty."""
    return None if p is None else [round(float(v), 4) for v in p]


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

    def run_messages(self, sim: SimView, mode: str, speed: float | None = None) -> list[Message]:
        """The ``run`` message and the true map's ``tiles`` (send them before the first frame);
        ``speed``: cycles per second shown."""
        planner = sim.planner
        state = sim.true_state() if self.truth else None
        self._truth = state.copy() if state is not None else None
        self._old = None
        self._compute = []
        grid = sim.grid
        run: Message = {
            "type": "run",
            "mode": mode,
            "width": grid.width,
            "height": grid.height,
            "name": grid.name,
            "truth": "tiles" if self._truth is not None else None,
            "start": list(sim.start),
            "goal": list(sim.goal),
            "planner": planner.name,
            "range": int(planner.detective_range),
            "connectivity": int(sim.connectivity),
            "controls": list(self.controls),
            "speed": speed,
            "resolution": grid.resolution,
            "origin": list(grid.origin) if grid.origin is not None else None,
        }
        return [run, *(tile_messages("truth", self._truth) if self._truth is not None else [])]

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

    def frame_messages(self, sim: SimView, frame: Frame) -> list[Message]:
        """The ``frame`` message of one :class:`~dplusplus.navigation.frames.Frame`, after the
        ``tiles`` of any layer whose change is too large for a list (the whole knowledge at
        the start)."""
        tiles: list[Message] = []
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
            if xs.size > MAX_LIST_CELLS:
                tiles += tile_messages("old", old.astype(np.uint8))
                old_reset, old_cells = False, []
            else:
                old_cells = np.column_stack([xs, ys]).tolist()
            self._old = old.copy()
        if frame.compute_s is not None:
            self._compute.append(frame.compute_s)
        c = np.asarray(self._compute)
        link = sim.link_stats() if sim.link_stats is not None else None
        changed = frame.changed
        if frame.index == 0 or len(changed) > MAX_LIST_CELLS:
            # frame 0 carries no changes: the knowledge so far, whole
            tiles += tile_messages("knowledge", sim.knowledge.state)
            changed = np.zeros((0, 3), dtype=np.int64)
        evidence = frame.evidence
        if evidence is not None and (frame.index == 0 or len(evidence) > MAX_LIST_CELLS):
            whole = sim.evidence()
            if whole is not None:  # the first picture of the evidence, or too large a change
                tiles += evidence_tiles(whole)
                evidence = np.zeros((0, 3), dtype=np.int64)
        return [*tiles, self._frame(sim, frame, changed, old_cells, old_reset, c, link, evidence)]

    def _frame(
        self,
        sim: SimView,
        frame: Frame,
        changed: np.ndarray,
        old_cells: list[list[int]] | None,
        old_reset: bool,
        c: np.ndarray,
        link: dict[str, Any] | None,
        evidence: np.ndarray | None,
    ) -> Message:
        d = frame.decision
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
            "evidence": evidence.tolist() if evidence is not None else None,
            "true_pose": _pose(frame.true_pose),
            "estimate": _pose(frame.estimate),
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
        #: The evidence levels (tenths of log-odds), once the feed sent any.
        self.evidence: np.ndarray | None = None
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
            truth = msg.get("truth")
            if isinstance(truth, list):  # rows of digits, as feeds before tiles sent it
                self.truth = np.frombuffer("".join(truth).encode("ascii"), dtype=np.uint8).reshape(h, w) - 48
                self.run["truth"] = "tiles"
            else:
                self.truth = np.zeros((h, w), dtype=np.uint8) if truth is not None else None
            self.old = np.zeros((h, w), dtype=bool)
            self.evidence = None
            self.trail, self.last, self.frames = [list(msg["start"])], None, 0
            return
        if self.run is None or self.knowledge is None or self.old is None:
            return
        if kind == "tiles" and msg.get("layer") == "evidence":
            w, h = int(self.run["width"]), int(self.run["height"])
            rows = decode_tile(msg, (w, h))
            if self.evidence is None:
                self.evidence = np.zeros((h, w), dtype=np.int8)
            self.evidence[msg["y"] : msg["y"] + msg["rows"]] = rows.astype(np.int16) + EVIDENCE_OFFSET
            return
        if kind == "tiles":
            layer = {"truth": self.truth, "knowledge": self.knowledge, "old": self.old}[msg["layer"]]
            if layer is not None:
                rows = decode_tile(msg, (int(self.run["width"]), int(self.run["height"])))
                layer[msg["y"] : msg["y"] + msg["rows"]] = rows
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
        if msg.get("evidence") is not None:
            if self.evidence is None:
                self.evidence = np.zeros(self.knowledge.shape, dtype=np.int8)
            for x, y, v in msg["evidence"]:
                self.evidence[y, x] = v
        if msg.get("old") is not None:
            if msg.get("old_reset"):
                self.old[:] = False
            for x, y in msg["old"]:
                self.old[y, x] = True
        if msg.get("trail") is not None:  # a snapshot's: the whole trail so far
            self.trail = [list(c) for c in msg["trail"]]
        elif msg.get("robot") and self.trail[-1] != list(msg["robot"]):
            self.trail.append(list(msg["robot"]))
        self.last = msg
        self.frames += 1

    def snapshot(self) -> list[Message]:
        """Messages that draw the picture so far on a fresh page: the run, its layers as
        ``tiles``, and the last frame with the trail."""
        if self.run is None or self.knowledge is None or self.old is None:
            return []
        out: list[Message] = [dict(self.run)]
        if self.truth is not None:
            out += tile_messages("truth", self.truth)
        if self.last is not None:
            out += tile_messages("knowledge", self.knowledge)
            out += tile_messages("old", self.old.astype(np.uint8))
            if self.evidence is not None:
                out += tile_messages("evidence", self.evidence.astype(np.int16) - EVIDENCE_OFFSET)
            frame = dict(self.last)
            frame.update(changed=[], truth=[], old=[], old_reset=False, trail=self.trail)
            if self.evidence is not None:
                frame["evidence"] = []
            out.append(frame)
        return out


__all__ = [
    "EVIDENCE_OFFSET",
    "LAYERS",
    "MAX_LIST_CELLS",
    "TILE_CELLS",
    "FrameEncoder",
    "Message",
    "RunPicture",
    "decode_tile",
    "edit_of",
    "evidence_tiles",
    "tile_messages",
]
