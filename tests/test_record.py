"""Recordings (--record RUN.mcap): read back with the mcap reader and with rosbags,
they hold what the run's JSON says; drive records too; a failed run leaves a readable file."""

from __future__ import annotations

import itertools
import json
import math
import signal
import socket
import threading
from contextlib import suppress
from pathlib import Path

import numpy as np
import pytest

import dplusplus as dpp
from dplusplus.link.framing import FrameDecoder
from dplusplus.link.messages import Report, decode
from dplusplus.outputs import partial_path
from dplusplus.ros import Recorder, cell_of_pose, cells_of_path, grid_from_occupancy, read_frames
from dplusplus.world.grid import UNKNOWN
from dplusplus.world.io import data_path, load_map
from helpers import (
    drive_argv,
    needs_extra,
    robot_sim_argv,
    run_dpp,
    spawn_dpp,
    start_robot_sim,
    wait_until,
)

# Every test here writes or reads a recording (tests/test_extras.py: what happens without).
needs_extra("record")

TIMEOUT_S = 90
MAZE = str(data_path("fig20_maze.txt"))
TRAP = str(data_path("u_trap.txt"))


def errors_of(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if not line.startswith("dpp: compiling")]


def with_mcap(path: Path) -> dict[str, list]:
    """Every message, decoded by mcap_ros2 (as Foxglove's own tools decode), by topic."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count > 0  # finished: a footer
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(msg)
    return out


def with_rosbags(path: Path) -> dict[str, list]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def cells_in_order(cells: list) -> list:
    """Consecutive repeats dropped (a frame where the robot did not move)."""
    out: list = []
    for c in cells:
        if not out or out[-1] != c:
            out.append(c)
    return out


@pytest.mark.slow
def test_navigate_recording_holds_the_runs_map_poses_and_path(tmp_path):
    rec = tmp_path / "run.mcap"
    d = run_dpp(
        "navigate",
        TRAP,
        "--start",
        "2,20",
        "--goal",
        "45,20",
        "--range",
        "5",
        "--json",
        "--record",
        str(rec),
        timeout=TIMEOUT_S,
    )
    assert d.returncode == 0, d.stderr
    run = json.loads(d.stdout)
    assert run["status"] == "reached"
    truth = load_map(TRAP)
    for topics in (with_mcap(rec), with_rosbags(rec)):
        assert len(topics["/map_true"]) == 1
        true_map = grid_from_occupancy(topics["/map_true"][0])
        assert np.array_equal(true_map.state, truth.state)
        poses = [list(cell_of_pose(true_map, m.pose)) for m in topics["/robot_pose"]]
        assert cells_in_order(poses) == run["trajectory"]
        assert len(poses) == run["steps"] + 1  # the start, then one per decision (no waits)
        assert [list(c) for c in cells_of_path(true_map, topics["/trajectory"][-1])] == run["trajectory"]
        assert [list(c) for c in cells_of_path(true_map, topics["/plan"][-1])] == [run["goal"]]
        known = grid_from_occupancy(topics["/map"][-1]).state
        seen = known != UNKNOWN
        assert seen.sum() > 0 and np.array_equal(known[seen], truth.state[seen])
        cycles = [json.loads(m.data) for m in topics["/dpp/cycle"]]
        assert cycles[-1]["status"] == "reached" and cycles[-1]["steps"] == run["steps"]
        assert cycles[-1]["length"] == pytest.approx(run["length"])
        assert {"/tf", "/dpp/markers"} <= set(topics)
        assert not any(t.startswith("/ir/") for t in topics)  # the window sensor has no beams


def test_read_frames_replays_the_run_frame_by_frame(tmp_path):
    grid = load_map(TRAP)
    path = tmp_path / "api.mcap"
    with Recorder(path) as rec:
        res = dpp.navigate(grid, (2, 20), (45, 20), dpp.DPlusPlus(detective_range=5), observers=[rec])
        rec.finish(res.status)
    frames = list(read_frames(path))
    assert len(frames) == len(res.cycles.compute_s) + 1
    assert [f["index"] for f in frames] == list(range(len(frames)))
    assert all(f["status"] == "running" for f in frames[:-1]) and frames[-1]["status"] == "reached"
    last = frames[-1]
    assert last["robot"] == [45, 20] == last["goal"] and last["trajectory"] == res.trajectory.tolist()
    assert np.array_equal(np.array(last["knowledge"]), res.knowledge)
    assert np.array_equal(np.array(last["true_map"]), grid.state)
    assert (last["width"], last["height"]) == (grid.width, grid.height)
    assert [f["compute_s"] for f in frames[1:]] == res.cycles.compute_s
    assert [tuple(f["waypoint"]) if f["waypoint"] else None for f in frames[1:]] == res.cycles.waypoint
    assert sum(f["closed"] for f in frames) == res.expanded_total
    assert max(f["range_used"] for f in frames) > 5  # the trap makes D++ widen
    # the changes rebuild the knowledge in every frame; the SELECT cells are new OLD cells
    known = np.full_like(res.knowledge, UNKNOWN)
    old: set = set()
    for f in frames:
        for x, y, v in f["changed"]:
            known[y, x] = v
        assert np.array_equal(known, np.array(f["knowledge"])), f["index"]
        now = {tuple(c) for c in f["old"]}
        assert {tuple(c) for c in f["select"]} == now - old
        old = now
        if f["path"] is not None:
            assert f["path"][0] == f["robot"] and f["path"][-1] == f["goal"]
    assert {tuple(c) for c in last["old"]} == {tuple(c) for c in np.argwhere(res.old_mask)[:, ::-1].tolist()}


def test_the_window_outline_is_the_window_the_decision_searched(tmp_path):
    grid = load_map(TRAP)
    path = tmp_path / "win.mcap"
    used: list = []
    with Recorder(path) as rec:
        res = dpp.navigate(
            grid,
            (2, 20),
            (45, 20),
            dpp.DPlusPlus(detective_range=5),
            observers=[rec, lambda sim, frame: used.append(frame.window)],
        )
        rec.finish(res.status)
    topics = with_rosbags(path)
    info = topics["/map_true"][0].info
    res_m, ox, oy, h = info.resolution, info.origin.position.x, info.origin.position.y, info.height
    drawn = []
    for array in topics["/dpp/markers"]:
        for m in array.markers:
            if m.ns == "window":
                if m.action == 2 or not m.points:
                    drawn.append(None)
                    continue
                xs, ys = [p.x for p in m.points], [p.y for p in m.points]
                x0, x1 = round((min(xs) - ox) / res_m), round((max(xs) - ox) / res_m) - 1
                y1, y0 = h - 1 - round((min(ys) - oy) / res_m), h - round((max(ys) - oy) / res_m)
                drawn.append((x0, y0, x1, y1))
    assert sum(w is not None for w in used) > 10
    assert drawn == [tuple(w) if w is not None else None for w in used]


def test_a_diffdrive_run_with_ir_sensors_records_their_ranges(tmp_path):
    rec = tmp_path / "ir.mcap"
    d = run_dpp(
        "navigate",
        MAZE,
        "--start",
        "0,0",
        "--goal",
        "6,5",
        "--robot",
        "diffdrive",
        "--sensor",
        "ir",
        "--range",
        "3",
        "--json",
        "--record",
        str(rec),
        timeout=TIMEOUT_S,
    )
    assert d.returncode == 0, d.stderr
    run = json.loads(d.stdout)
    topics = with_mcap(rec)
    names = {"long_front", "long_left", "long_right", "short_front", "short_left", "short_right"}
    assert {t for t in topics if t.startswith("/ir/")} == {f"/ir/{n}" for n in names}
    ranges = [m.range for m in topics["/ir/long_front"]]
    assert len(ranges) == len(topics["/robot_pose"]) - 1  # every cycle, not the start
    assert any(0.2 <= r <= 1.5 for r in ranges)  # a reading, in metres
    assert topics["/ir/long_front"][0].header.frame_id == "ir_long_front"
    assert {t.child_frame_id for t in topics["/tf_static"][0].transforms} == {f"ir_{n}" for n in names}
    frames = list(read_frames(rec))
    assert frames[-1]["trajectory"] == run["trajectory"]
    assert frames[-1]["resolution"] == pytest.approx(0.3)  # the IR sensor's 30 cm cells
    assert {f["heading_deg"] for f in frames} <= {0.0, 90.0, 180.0, 270.0}


def test_zero_cycle_time_still_gives_increasing_log_times(tmp_path):
    from mcap.reader import make_reader

    rec = tmp_path / "zero.mcap"
    d = run_dpp(
        "navigate",
        MAZE,
        "--start",
        "0,0",
        "--goal",
        "6,5",
        "--cycle-ms",
        "0",
        "--record",
        str(rec),
        timeout=TIMEOUT_S,
    )
    assert d.returncode == 0, d.stderr
    with open(rec, "rb") as f:
        times = [m.log_time for _, c, m in make_reader(f).iter_messages(topics=["/dpp/cycle"])]
    assert len(times) > 2 and all(b > a for a, b in itertools.pairwise(times))


def test_an_error_midway_leaves_a_finished_file(tmp_path):
    path = tmp_path / "broken.mcap"

    def fail_at_5(sim, frame):
        if frame.index == 5:
            raise RuntimeError("an observer fails")

    with pytest.raises(RuntimeError), Recorder(path) as rec:
        dpp.navigate(
            load_map(TRAP), (2, 20), (45, 20), dpp.DPlusPlus(detective_range=5), observers=[rec, fail_at_5]
        )
    frames = list(read_frames(path))
    assert [f["index"] for f in frames] == list(range(7))  # frames 0-5, then the end
    assert frames[-1]["status"] == "error" and frames[-1]["end"]
    assert frames[-1]["robot"] == frames[-2]["robot"]
    assert len(with_rosbags(path)["/robot_pose"]) == 6


def test_bad_record_paths_are_one_line_exit_2_before_the_run(tmp_path):
    for bad, needle in ((tmp_path / "no" / "run.mcap", "no such folder"), (tmp_path, "that is a folder")):
        d = run_dpp(
            "navigate",
            MAZE,
            "--start",
            "0,0",
            "--goal",
            "6,5",
            "--json",
            "--record",
            str(bad),
            timeout=TIMEOUT_S,
        )
        lines = errors_of(d.stderr)
        assert d.returncode == 2 and d.stdout == "", d.stderr
        assert len(lines) == 1 and f"--record {bad}:" in lines[0] and needle in lines[0]
    assert not (tmp_path / "no").exists()
    # a run that fails before its start leaves no file
    unused = tmp_path / "unused.mcap"
    d = run_dpp(*drive_argv("/dev/no-such-tty", "--record", str(unused), run=False), timeout=TIMEOUT_S)
    assert d.returncode == 2 and len(errors_of(d.stderr)) == 1, d.stderr
    assert not unused.exists()


# -- dpp drive ------------------------------------------------------------------------


def robot(procs, *argv: str) -> str:
    return start_robot_sim(procs, *robot_sim_argv(*argv), timeout=TIMEOUT_S)[1]


def relay(url: str) -> tuple[str, list[Report]]:
    """A loopback relay in front of the robot at ``url`` (socket://HOST:PORT): its own URL,
    and the REPORTs the robot has sent through it so far."""
    host, port = url[len("socket://") :].rsplit(":", 1)
    server = socket.create_server(("127.0.0.1", 0))
    reports: list[Report] = []

    def pipe(src: socket.socket, dst: socket.socket, seen: list[Report] | None) -> None:
        frames = FrameDecoder()
        with suppress(OSError), src, dst:
            while data := src.recv(4096):
                dst.sendall(data)
                if seen is not None:
                    seen += [m for m, _, _ in map(decode, frames.feed(data)) if isinstance(m, Report)]

    def serve() -> None:
        with server:
            near, _ = server.accept()
        far = socket.create_connection((host, int(port)), timeout=TIMEOUT_S)
        far.settimeout(None)
        threading.Thread(target=pipe, args=(far, near, reports), daemon=True).start()
        pipe(near, far, None)

    threading.Thread(target=serve, daemon=True).start()
    return f"socket://127.0.0.1:{server.getsockname()[1]}", reports


@pytest.mark.slow
def test_drive_records_the_robots_run(procs, tmp_path):
    port = robot(procs, "--pty", "--turn-s", "0.05", "--forward-s", "0.05")
    rec = tmp_path / "drive.mcap"
    d = run_dpp(*drive_argv(port, "--record", str(rec)), timeout=TIMEOUT_S)
    assert d.returncode == 0, d.stderr
    run = json.loads(d.stdout)
    assert run["status"] == "reached"
    for topics in (with_mcap(rec), with_rosbags(rec)):
        assert "/map_true" not in topics  # the host has no true map
        geo = grid_from_occupancy(topics["/map"][-1])
        assert (geo.width, geo.height) == (7, 6)
        poses = [list(cell_of_pose(geo, m.pose)) for m in topics["/robot_pose"]]
        assert cells_in_order(poses) == run["trajectory"]
        assert poses[-1] == run["robot"]["cell"]
        rangers = {t for t in topics if t.startswith("/ir/")}
        assert rangers and all(t.startswith("/ir/ranger") for t in rangers)  # the robot's, from HELLO
        assert all(len(topics[t]) == len(poses) - 1 for t in rangers)  # every cycle, not the start
    frames = list(read_frames(rec))
    assert frames[-1]["status"] == "reached" and frames[-1]["trajectory"] == run["trajectory"]
    assert frames[-1]["true_map"] is None


@pytest.mark.slow
def test_drive_link_lost_and_interrupted_runs_leave_readable_files(procs, tmp_path):
    # the line goes silent 2 s into the session: a move or two on this robot's default speeds
    port = robot(procs, "--listen=127.0.0.1:0", "--faults", "outage=30@2", "--watchdog", "0.5")
    lost = tmp_path / "lost.mcap"
    d = run_dpp(*drive_argv(port, "--record", str(lost), "--link-timeout", "1"), timeout=TIMEOUT_S)
    assert d.returncode == 6, d.stderr
    run = json.loads(d.stdout)
    frames = list(read_frames(lost))
    # the loop's own last frame shows the end (no repeated frame marked "end" is needed)
    assert frames[-1]["status"] == "link_lost" and not frames[-1].get("end")
    assert [f["status"] for f in frames].count("link_lost") == 1
    assert frames[-1]["trajectory"] == run["trajectory"]
    if run["robot"] is not None:  # (None: lost before the robot's first report)
        assert frames[-1]["robot"] == run["robot"]["cell"]

    # Ctrl-C (and SIGTERM) midway: a slow robot, the host stopped after its first moves
    port, reports = relay(robot(procs, "--listen=127.0.0.1:0", "--turn-s", "0.5", "--forward-s", "0.6"))
    cut = tmp_path / "cut.mcap"
    host = spawn_dpp(*drive_argv(port, "--record", str(cut)))
    procs.append(host)
    # written as cut.partial.mcap until the run ends
    wait_until(partial_path(cut).exists, TIMEOUT_S, f"dpp drive to start {cut.name}")
    # into the run (its moves take several seconds on this robot): once it has left its start
    wait_until(lambda: any((r.x, r.y) != (0, 0) for r in reports), TIMEOUT_S, "the robot's first move")
    host.send_signal(signal.SIGTERM)
    out, err = host.communicate(timeout=TIMEOUT_S)
    assert host.returncode == 130 and "Traceback" not in err, err
    run = json.loads(out)  # the run's JSON still comes out, the robot stopped
    assert run["status"] == "interrupted" and run["commands"][-1][1] == "STOP"
    frames = list(read_frames(cut))
    assert frames[0]["index"] == 0 and frames[0]["robot"] == [0, 0]
    assert frames[-1]["status"] == "interrupted" and frames[-1]["end"]


def test_big_maps_and_long_runs_send_maps_and_paths_less_often_and_replay_exactly(tmp_path, monkeypatch):
    from dplusplus.ros import record

    monkeypatch.setattr(record, "MAP_CELLS_PER_FRAME", 100)  # the trap's 1920 cells: every 19th
    monkeypatch.setattr(record, "PATH_POSES_PER_FRAME", 4)
    grid = load_map(TRAP)
    path = tmp_path / "sparse.mcap"
    seen = []

    def truth(sim, frame):
        old = sim.planner.old_mask
        old = old.copy() if old is not None and old.shape == sim.knowledge.state.shape else None
        seen.append((sim.knowledge.state.copy(), list(map(list, sim.trajectory)), old))

    with Recorder(path) as rec:
        res = dpp.navigate(grid, (2, 20), (45, 20), dpp.DPlusPlus(detective_range=5), observers=[rec, truth])
        rec.finish(res.status)
    frames = list(read_frames(path))
    assert len(frames) == len(seen)
    for f, (known, trajectory, old) in zip(frames, seen):
        assert np.array_equal(np.array(f["knowledge"]), known), f["index"]
        assert f["trajectory"] == trajectory, f["index"]
        if old is not None:
            assert {tuple(c) for c in f["old"]} == {tuple(c) for c in np.argwhere(old)[:, ::-1].tolist()}
    topics = with_mcap(path)
    assert len(topics["/map"]) < len(frames) // 10 and len(topics["/trajectory"]) < len(frames) // 2
    assert np.array_equal(grid_from_occupancy(topics["/map"][-1]).state, res.knowledge)  # the end's
    assert [
        list(c) for c in cells_of_path(grid_from_occupancy(topics["/map"][-1]), topics["/trajectory"][-1])
    ] == res.trajectory.tolist()


def _levels_from(cycles: list[dict], size: tuple[int, int]) -> list[np.ndarray]:
    """The evidence levels after each recorded cycle, rebuilt with zlib and base64 alone from
    the cycle JSON's ``evidence_tiles`` (bytes: level + 15) and ``evidence`` changes."""
    import base64
    import zlib

    w, h = size
    levels = np.zeros((h, w), dtype=np.int64)
    out = []
    for c in cycles:
        for tile in c.get("evidence_tiles") or []:
            raw = np.frombuffer(zlib.decompress(base64.b64decode(tile["data"])), dtype=np.uint8)
            levels[tile["y"] : tile["y"] + tile["rows"]] = raw.reshape(tile["rows"], w).astype(np.int64) - 15
        for x, y, level in c["evidence"]:
            levels[y, x] = level
        out.append(levels.copy())
    return out


def test_a_host_s_evidence_and_a_body_s_poses_are_in_the_recording(tmp_path):
    """A ``dpp drive`` host's run: each ``/dpp/cycle`` carries the evidence (the first picture
    as tiles, then the cells that changed) and the body's two poses; read with the mcap
    reader they rebuild the host's own levels after every frame, and read_frames gives them."""
    from dplusplus.navigation.frames import evidence_levels
    from helpers import drifting_poses, maze_host

    path = tmp_path / "drive.mcap"
    seen: list[tuple] = []
    with Recorder(path, true_map=False) as rec:

        def keep(view, frame):
            seen.append((evidence_levels(view.evidence()), frame.true_pose, frame.estimate))

        host = maze_host(rec, keep, poses=drifting_poses)
        res = host.run()
        rec.finish(res.status)
    assert res.status == "reached"
    topics = with_mcap(path)
    cycles = [json.loads(m.data) for m in topics["/dpp/cycle"]]
    assert len(cycles) == len(seen) > 3
    assert "evidence_tiles" in cycles[0] and cycles[0]["evidence"] == []
    assert not any("evidence_tiles" in c for c in cycles[1:])  # after the first: the changes only
    assert sum(len(c["evidence"]) for c in cycles) > 0
    size = (cycles[0]["width"], cycles[0]["height"])
    for c, levels, (want, true, est) in zip(cycles, _levels_from(cycles, size), seen):
        assert np.array_equal(levels, want), c["index"]
        assert c["true_pose"] == pytest.approx(list(true)) and c["estimate"] == pytest.approx(list(est))
    assert (seen[-1][0] >= 4).any()  # walls seen: the levels are not all zero
    # the two poses as ROS poses too, in metres (y up) and yaw: as a viewer shows them
    res, h = cycles[0]["resolution"], cycles[0]["height"]
    for topic, which in (("/dpp/true_pose", 1), ("/dpp/estimate", 2)):
        assert len(topics[topic]) == len(seen)
        for msg, want in zip(topics[topic], seen):
            x, y, yaw = want[which]
            p, q = msg.pose.position, msg.pose.orientation
            assert (p.x, p.y) == pytest.approx((x * res, (h - y) * res))
            turn = (math.degrees(2 * math.atan2(q.z, q.w)) - yaw + 180.0) % 360.0 - 180.0
            assert turn == pytest.approx(0.0, abs=1e-6)
    frames = list(read_frames(path))
    assert len(frames) == len(seen)
    for f, (want, true, est) in zip(frames, seen):
        assert np.array_equal(np.array(f["evidence_levels"]), want), f["index"]
        assert f["true_pose"] == pytest.approx(list(true)) and f["estimate"] == pytest.approx(list(est))
        assert "evidence_tiles" not in f


def test_a_simulation_records_no_evidence_and_no_poses(tmp_path):
    path = tmp_path / "nav.mcap"
    with Recorder(path) as rec:
        res = dpp.navigate(load_map(MAZE), (0, 0), (6, 5), dpp.DPlusPlus(3), observers=[rec])
        rec.finish(res.status)
    topics = with_mcap(path)
    assert "/dpp/true_pose" not in topics and "/dpp/estimate" not in topics
    cycles = [json.loads(m.data) for m in topics["/dpp/cycle"]]
    assert cycles and all(c["evidence"] is None and "evidence_tiles" not in c for c in cycles)
    assert all(c["true_pose"] is None and c["estimate"] is None for c in cycles)
    assert all(f["evidence_levels"] is None for f in read_frames(path))
