"""dpp monitor without a browser: the simulator's live edits, what D++ shows, the
messages, the server (Starlette's TestClient), the feeds and the command line."""

from __future__ import annotations

import json
import signal
import socket
import time
from contextlib import ExitStack

import numpy as np
import pytest

import dplusplus as dpp
from dplusplus.errors import InputError
from dplusplus.navigation.control import SetGoal, SetObstacle
from dplusplus.simulation.navigate import Simulator, navigate
from dplusplus.world.grid import BLOCKED, FREE, UNKNOWN, Grid
from helpers import (
    U_TRAP,
    U_TRAP_RUN,
    drive_argv,
    maze_host,
    needs_extra,
    robot_sim_argv,
    run_dpp,
    spawn_dpp,
    start_robot_sim,
    wait_until,
)

pytest.importorskip("starlette", reason="needs the monitor extra (starlette is not installed)")
pytest.importorskip("uvicorn", reason="needs the monitor extra (uvicorn is not installed)")
pytest.importorskip("websockets", reason="needs the monitor extra (websockets is not installed)")

from dplusplus.monitor.encode import FrameEncoder, RunPicture, decode_tile
from dplusplus.monitor.feed import MonitorFeed, parse_address
from dplusplus.monitor.server import MAX_MESSAGE, SIM_CONTROLS, parse_command

# Starlette asks for httpx2 in its TestClient; httpx is what the test extra installs.
pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx`")

CORRIDOR = Grid.empty(30, 9)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- the simulator's edits ---------------------------------------------------------
def test_an_obstacle_added_on_the_way_is_seen_and_avoided():
    sim = Simulator(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3))
    for _ in range(3):
        sim.step()
    wall = [(15, y) for y in range(8)]  # a wall with one gap, at y = 8
    for cell in wall:
        sim.set_obstacle(cell)
    assert sim.world.static[4, 15] == BLOCKED and sim.world.grid.state[4, 15] == BLOCKED
    assert sim.knowledge.state[4, 15] == UNKNOWN  # not seen yet: only the world changed
    while sim.step():
        pass
    r = sim.result()
    assert r.status == "reached"
    assert not set(wall) & {tuple(c) for c in r.trajectory.tolist()}
    assert (15, 8) in {tuple(c) for c in r.trajectory.tolist()}  # through the gap
    assert r.knowledge[4, 15] == BLOCKED


def test_a_removed_obstacle_frees_the_world():
    g = Grid.empty(10, 5)
    g.state[:, 5] = BLOCKED
    sim = Simulator(g, (1, 2), (8, 2), dpp.DPlusPlus(2))
    sim.set_obstacle((5, 2), blocked=False)
    assert sim.world.static[2, 5] == FREE
    while sim.step():
        pass
    assert sim.result().status == "reached"


@pytest.mark.parametrize(
    ("cell", "what"),
    [((30, 1), "outside"), ((1, 4), "robot"), ((28, 4), "goal"), ((1.5, 2), "pair of integers")],
)
def test_bad_obstacles_are_refused(cell, what):
    sim = Simulator(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3))
    with pytest.raises(InputError, match=what):
        sim.set_obstacle(cell)


def test_observers_read_a_view_and_their_commands_wait_for_the_loop():
    seen, replies = [], []

    def observe(view, f):
        with pytest.raises(AttributeError):
            view.here = (0, 0)
        assert not hasattr(view, "set_obstacle") and not hasattr(view, "step")
        if f.index == 2:
            view.controls.put(SetObstacle((20, 4)), replies.append)  # carried out between cycles
            view.controls.put(SetObstacle((30, 4)), replies.append)  # off the map: refused
            seen.append(view.world.static[4, 20])
        if f.index == 3:
            seen.append(view.world.static[4, 20])

    res = navigate(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3), observers=[observe])
    assert seen == [FREE, BLOCKED] and res.status == "reached"
    assert replies[0] is None and isinstance(replies[1], InputError) and "outside" in str(replies[1])


def test_queued_commands_are_carried_out_in_order_and_a_toggle_flips_the_cell():
    sim = Simulator(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3))
    sim.controls.put(SetObstacle((20, 4)))
    sim.controls.put(SetObstacle((20, 4)))  # a toggle: free again
    sim.controls.put(SetObstacle((21, 4), blocked=True))
    sim.controls.put(SetGoal((2, 7)))
    assert sim.world.static[4, 21] == FREE and len(sim.controls) == 4  # nothing yet
    sim.step()
    assert sim.world.static[4, 20] == FREE and sim.world.static[4, 21] == BLOCKED
    assert sim.goal == (2, 7) and len(sim.controls) == 0
    with pytest.raises(TypeError):
        sim.controls.put("goal")


@pytest.mark.parametrize("algo", ["dpp", "dstar-lite", "dstar", "lss-lrta"])
def test_moving_the_goal_resets_the_planner_and_the_run_reaches_it(algo):
    from dplusplus.planners.registry import make_planner

    sim = Simulator(CORRIDOR, (1, 4), (28, 4), make_planner(algo, detective_range=3))
    for _ in range(8):
        sim.step()
    sim.set_goal((2, 7))
    assert sim.goal == (2, 7)
    while sim.step():
        pass
    r = sim.result()
    assert r.status == "reached" and tuple(r.trajectory[-1]) == (2, 7)


def test_a_new_goal_reopens_an_ended_run_and_a_blocked_goal_is_refused():
    sim = Simulator(CORRIDOR, (1, 4), (5, 4), dpp.DPlusPlus(3))
    while sim.step():
        pass
    assert sim.result().status == "reached"
    sim.set_obstacle((10, 4))
    with pytest.raises(InputError, match="blocked"):
        sim.set_goal((10, 4))
    with pytest.raises(InputError, match="outside"):
        sim.set_goal((-1, 4))
    sim.set_goal((20, 4))
    assert sim.running
    while sim.step():
        pass
    assert sim.result().status == "reached" and sim.here == (20, 4)


# -- what D++ shows --------------------------------------------------------------------
def test_dpp_shows_its_path_window_and_select_cells():
    frames = []
    g = Grid.from_passable(
        np.array(
            [
                [c == "." for c in row]
                for row in ["..........", ".######...", "......#...", ".####.#.#.", "......#.#."]
            ]
        )
    )
    planner = dpp.DPlusPlus(detective_range=2)
    olds = []
    res = navigate(
        g,
        (0, 0),
        (9, 4),
        planner,
        observers=[lambda sim, f: (frames.append(f), olds.append(sim.planner.old_mask.copy()))],
    )
    assert res.status == "reached"
    searched = 0
    for i, f in enumerate(frames[1:], start=1):
        d = f.decision
        if d.move is None:
            continue
        assert f.path is not None
        decided_at = frames[i - 1].robot
        assert tuple(f.path[0]) == decided_at and tuple(f.path[1]) == d.move
        assert tuple(f.path[-1]) == (d.waypoint if d.range_used else res.goal)
        if d.range_used == 0:  # kept to the path to the goal: no search
            assert f.window is None and f.select is None
            continue
        searched += 1
        x0, y0, x1, y1 = f.window
        assert (x0, y0, x1, y1) == (
            max(0, decided_at[0] - d.range_used),
            max(0, decided_at[1] - d.range_used),
            min(9, decided_at[0] + d.range_used),
            min(4, decided_at[1] + d.range_used),
        )
        for x, y in f.select.tolist():
            assert x0 <= x <= x1 and y0 <= y <= y1
            assert olds[i][y, x]  # closed, so OLD now
            assert i == 1 or not olds[i - 1][y, x]  # and NEW before the cycle
        if d.waypoint != res.goal:
            assert list(d.waypoint) in f.select.tolist()  # Step 9 picks a SELECT cell
    assert searched > 3


def test_a_planner_without_a_view_shows_none():
    from dplusplus.planners.registry import make_planner

    frames = []
    navigate(CORRIDOR, (1, 4), (8, 4), make_planner("apf"), observers=[lambda sim, f: frames.append(f)])
    assert all(f.path is None and f.select is None and f.window is None for f in frames)


def test_ir_beams_are_in_the_frames():
    from dplusplus.sensing.ir import PAPER_BEAMS, IRSensor
    from dplusplus.world.motion import DiffDrive

    g = Grid.empty(12, 6)
    g.state[:, 8] = BLOCKED
    g.state[5, 8] = FREE
    frames = []
    navigate(
        g,
        (1, 2),
        (10, 2),
        dpp.DPlusPlus(3, connectivity=4),
        IRSensor(),
        robot=DiffDrive(heading="E"),
        observers=[lambda sim, f: frames.append(f)],
    )
    beams = frames[1].beams
    assert len(beams) == len(PAPER_BEAMS)
    assert [a for a, _, _ in beams] == [(frames[1].heading_deg + b.angle_deg) % 360 for b in PAPER_BEAMS]
    assert any(hit for f in frames for _, _, hit in f.beams)


# -- the messages ------------------------------------------------------------------------
def test_the_messages_rebuild_the_run_and_a_late_page_gets_it_whole():
    enc, picture, sims = FrameEncoder(SIM_CONTROLS), RunPicture(), []

    def observe(sim, f):
        if f.index == 0:
            for msg in enc.run_messages(sim, "test"):
                picture.apply(json.loads(json.dumps(msg)))
        if f.index == 5:  # an observer changes nothing itself: the loop carries out its command
            sim.controls.put(SetObstacle((20, 4)), lambda error: picture.apply(enc.world_message(sim)))
        for msg in enc.frame_messages(sim, f):
            picture.apply(json.loads(json.dumps(msg)))
        sims.append(sim)

    res = navigate(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3), observers=[observe])
    sim = sims[-1]
    assert np.array_equal(picture.knowledge, res.knowledge)
    assert np.array_equal(picture.old, res.old_mask)
    assert np.array_equal(picture.truth, sim.world.static) and picture.truth[4, 20] == BLOCKED
    assert picture.trail == res.trajectory.tolist()
    assert picture.last["status"] == "reached"
    assert picture.last["compute"]["median"] == pytest.approx(res.cycle_stats["median"])
    late = RunPicture()
    for msg in picture.snapshot():
        late.apply(json.loads(json.dumps(msg)))
    assert np.array_equal(late.knowledge, res.knowledge) and np.array_equal(late.old, res.old_mask)
    assert np.array_equal(late.truth, picture.truth)


# -- the page's messages, validated --------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("{not json", "malformed JSON"),
        ("[1, 2]", "JSON object"),
        ('{"type": "launch"}', "unknown message type"),
        ('{"kind": "play"}', "unknown message type"),
        ('{"type": "obstacle", "cell": [30, 2]}', "outside the 30x9 map"),
        ('{"type": "obstacle", "cell": [-1, 2]}', "outside"),
        ('{"type": "goal", "cell": [1, "2"]}', "two integers"),
        ('{"type": "goal", "cell": [true, 2]}', "two integers"),
        ('{"type": "obstacle", "cell": [1, 2], "blocked": "yes"}', "true or false"),
        ('{"type": "speed", "value": 0}', "cycles per second"),
        ('{"type": "speed", "value": NaN}', "cycles per second"),
        ('{"type": "restart", "planner": "rm -rf", "range": 3}', "planner"),
        ('{"type": "restart", "planner": "dpp", "range": 0}', "range"),
        ('{"type": "seek", "index": 1}', "does not apply"),
        ('{"type": "play", "pad": "' + "x" * MAX_MESSAGE + '"}', "too large"),
    ],
)
def test_bad_page_messages_are_refused(text, what):
    with pytest.raises(InputError, match=what):
        parse_command(text, (30, 9), (*SIM_CONTROLS, "restart"))


def test_good_page_messages_pass():
    ok = (*SIM_CONTROLS, "restart")
    assert parse_command('{"type": "obstacle", "cell": [29, 8]}', (30, 9), ok)["cell"] == [29, 8]
    assert parse_command(b'{"type": "speed", "value": 50}', (30, 9), ok)["value"] == 50
    assert parse_command('{"type": "restart", "planner": "dstar-lite", "range": 4}', (30, 9), ok)
    with pytest.raises(InputError, match="takes no commands"):
        parse_command('{"type": "pause"}', (30, 9), ())


def test_feed_addresses():
    assert parse_address("8765") == ("127.0.0.1", 8765, None)
    assert parse_address("10.0.0.2:9000") == ("10.0.0.2", 9000, None)
    assert parse_address("[::1]:9000") == ("::1", 9000, None)
    assert parse_address("http://10.0.0.2:9000/?token=abc") == ("10.0.0.2", 9000, "abc")
    for bad in ("", "host:", "a:b:c", "99999", "0", "http://host/"):
        with pytest.raises(InputError, match="--monitor"):
            parse_address(bad)


# -- the server, through Starlette's TestClient ------------------------------------------------
@pytest.fixture
def demo_client():
    from starlette.testclient import TestClient

    from dplusplus.monitor.server import DemoSource, Hub, create_app

    hub = Hub(None)
    source = DemoSource(hub, speed=200.0, hold_s=30.0)
    with TestClient(create_app(hub, source)) as client:
        yield client, source


def _until(ws, kind: str, limit: int = 2000, **fields):
    for _ in range(limit):
        msg = ws.receive_json()
        if msg["type"] == kind and all(msg.get(k) == v for k, v in fields.items()):
            return msg
    raise AssertionError(f"no {kind} message {fields}")


def test_the_page_gets_the_run_and_bad_messages_get_errors(demo_client):
    client, _ = demo_client
    assert client.get("/").status_code == 200 and "monitor.js" in client.get("/").text
    assert "dppMonitor" in client.get("/static/monitor.js").text
    with client.websocket_connect("/ws") as ws:
        hello = ws.receive_json()
        assert hello["type"] == "hello" and "dpp" in hello["planners"]
        run = _until(ws, "run")
        assert (run["width"], run["height"]) == (48, 40) and run["truth"] == "tiles"
        tile = _until(ws, "tiles", layer="truth")  # the true map, compact, in one band of rows
        truth = decode_tile(tile, (48, 40))
        assert (tile["y"], tile["rows"]) == (0, 40) and np.array_equal(truth, dpp.load_map(U_TRAP).state)
        ws.send_text('{"type": "pause"}')
        _until(ws, "ok", command="pause")
        for bad in (
            "{oops",
            '{"type": "teleport"}',
            '{"type": "obstacle", "cell": [48, 0]}',
            "x" * (MAX_MESSAGE + 1),
            '{"type": "goal", "cell": [24, 24]}'.replace("24, 24", "0"),
        ):
            ws.send_text(bad)
            assert _until(ws, "error")["error"]
        ws.send_bytes(b"\xff\xfe")
        assert "malformed" in _until(ws, "error")["error"]
        # the server and the run go on: a step and an obstacle work
        ws.send_text('{"type": "step"}')
        frame = _until(ws, "frame")
        ws.send_text(json.dumps({"type": "obstacle", "cell": [0, 0]}))
        world = _until(ws, "world")
        assert world["truth"] == [[0, 0, BLOCKED]]
        ws.send_text(json.dumps({"type": "obstacle", "cell": [0, 0]}))  # a toggle
        assert _until(ws, "world")["truth"] == [[0, 0, FREE]]
        ws.send_text(json.dumps({"type": "goal", "cell": list(frame["robot"])}))  # the robot's own cell
        assert _until(ws, "world")["status"] == "reached"
        ws.send_text(json.dumps({"type": "goal", "cell": [24, 3]}))
        ws.send_text('{"type": "play"}')
        assert _until(ws, "frame", status="reached")["robot"] == [24, 3]


def test_restart_takes_another_planner(demo_client):
    client, _ = demo_client
    with client.websocket_connect("/ws") as ws:
        _until(ws, "run")
        ws.send_text(json.dumps({"type": "restart", "planner": "dstar-lite", "range": 4}))
        run = _until(ws, "run", planner="dstar-lite")
        assert run["controls"] and "restart" in run["controls"]
        assert _until(ws, "frame", status="reached")["robot"] == [24, 3]


def test_a_token_is_needed_off_the_loopback_address():
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from dplusplus.monitor.server import Hub, create_app, new_token

    assert new_token("127.0.0.1") is None and new_token("localhost") is None
    token = new_token("0.0.0.0")
    assert token and len(token) >= 16 and token != new_token("0.0.0.0")
    with TestClient(create_app(Hub(token))) as client:
        for path in ("/ws", "/ws?token=wrong", "/feed", "/feed?token=" + token[:-1]):
            with pytest.raises(WebSocketDisconnect) as e, client.websocket_connect(path) as ws:
                ws.receive_json()
            assert e.value.code == 1008
        with client.websocket_connect(f"/ws?token={token}") as ws:
            assert ws.receive_json()["type"] == "hello"


def test_a_feed_reaches_the_pages_and_their_commands_reach_it():
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from dplusplus.monitor.server import Hub, create_app

    with TestClient(create_app(Hub(None))) as client, client.websocket_connect("/ws") as page:
        page.receive_json()
        page.send_text('{"type": "pause"}')
        assert "no commands" in _until(page, "error")["error"]
        with client.websocket_connect("/feed") as feed:
            assert feed.receive_json() == {"type": "pages", "count": 1}  # the pages watching
            feed.send_text(
                json.dumps(
                    {
                        "type": "run",
                        "mode": "navigate",
                        "width": 4,
                        "height": 3,
                        "truth": ["0000", "0000", "0000"],
                        "start": [0, 0],
                        "goal": [3, 2],
                        "controls": ["pause", "obstacle"],
                    }
                )
            )
            assert _until(page, "run")["width"] == 4
            page.send_text('{"type": "obstacle", "cell": [2, 1]}')
            assert feed.receive_json() == {"type": "command", "command": {"type": "obstacle", "cell": [2, 1]}}
            _until(page, "ok")
            page.send_text('{"type": "obstacle", "cell": [4, 1]}')
            assert "outside the 4x3 map" in _until(page, "error")["error"]
            with pytest.raises(WebSocketDisconnect) as refused, client.websocket_connect("/feed") as second:
                second.receive_json()  # one feed at a time
            assert refused.value.code == 1013
        assert _until(page, "feed_closed")


_RUN = {
    "type": "run",
    "mode": "navigate",
    "width": 4,
    "height": 3,
    "truth": ["0000", "0000", "0000"],
    "start": [0, 0],
    "goal": [3, 2],
    "controls": ["pause", "obstacle"],
}


def test_bad_feed_messages_get_errors_and_the_feed_goes_on():
    from starlette.testclient import TestClient

    from dplusplus.monitor.server import Hub, create_app

    with TestClient(create_app(Hub(None))) as client, client.websocket_connect("/ws") as page:
        page.receive_json()
        with client.websocket_connect("/feed") as feed:
            assert feed.receive_json() == {"type": "pages", "count": 1}
            feed.send_text(json.dumps({"type": "frame", "robot": [0, 0]}))  # before any run
            assert "no run yet" in feed.receive_json()["error"]
            feed.send_text(json.dumps(_RUN))
            assert _until(page, "run")["width"] == 4
            for bad, what in [
                ("{oops", "malformed"),
                ("[1]", "JSON object"),
                ('{"type": "boom"}', "unknown"),
                (json.dumps({"type": "frame", "changed": [[9, 0, 1]]}), "outside the 4x3"),
                (json.dumps({"type": "frame", "old": [[0, -1]]}), "outside"),
                (json.dumps({"type": "frame", "robot": [4, 0]}), "outside"),
                (json.dumps({"type": "world", "truth": [[1, 1, 7]]}), "0, 1 or 2"),
                (json.dumps({"type": "frame", "changed": "x"}), "list"),
                (json.dumps({**_RUN, "controls": 5}), "controls"),
                (json.dumps({**_RUN, "truth": ["00"]}), "truth"),
                (json.dumps({**_RUN, "width": "4"}), "width"),
            ]:
                feed.send_text(bad)
                msg = feed.receive_json()
                assert msg["type"] == "error" and what in msg["error"], (bad, msg)
            # the feed was not dropped: a good frame still reaches the page
            feed.send_text(json.dumps({"type": "frame", "index": 1, "robot": [1, 0], "changed": [[1, 0, 0]]}))
            assert _until(page, "frame")["robot"] == [1, 0]


def test_another_site_may_not_drive_a_run():
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from dplusplus.monitor.server import DemoSource, Hub, create_app, own_origin

    hub = Hub(None)
    with TestClient(create_app(hub, DemoSource(hub, speed=50.0))) as client:
        for headers, path in [
            ({"origin": "http://evil.example"}, "/ws"),
            ({"origin": "http://testserver:8080"}, "/ws"),
            ({"origin": "null"}, "/ws"),
            ({"origin": "http://testserver"}, "/feed"),
        ]:  # no browser page feeds a run
            with (
                pytest.raises(WebSocketDisconnect) as e,
                client.websocket_connect(path, headers=headers) as ws,
            ):
                ws.receive_json()
            assert e.value.code == 1008
        with client.websocket_connect("/ws", headers={"origin": "http://testserver"}) as ws:
            assert ws.receive_json()["type"] == "hello"
    assert own_origin("http://localhost:8765", ("127.0.0.1", 8765), "127.0.0.1:8765", None)
    assert own_origin("http://[::1]:8765", ("127.0.0.1", 8765), "x", None)
    assert not own_origin("http://localhost:8766", ("127.0.0.1", 8765), "localhost:8766", None)
    assert not own_origin("http://evil.example:8765", ("127.0.0.1", 8765), "evil.example:8765", None)
    # off the loopback address, with a token, the host name the page was reached by
    assert own_origin("http://robots.lan:8765", ("10.0.0.2", 8765), "robots.lan:8765", "t")


def test_a_busy_monitor_tells_the_feed_why():
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from dplusplus.monitor.server import DemoSource, Hub, create_app

    hub = Hub(None)
    with (
        TestClient(create_app(hub, DemoSource(hub, speed=50.0))) as client,
        pytest.raises(WebSocketDisconnect) as e,
        client.websocket_connect("/feed") as feed,
    ):
        feed.receive_json()
    assert e.value.code == 1013 and "demo" in e.value.reason


def test_a_feed_refused_by_a_busy_monitor_says_why(start_monitor):
    import io

    _, _, port = start_monitor("--demo")
    out = io.StringIO()
    res = navigate(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3), observers=[MonitorFeed(str(port), err=out)])
    assert res.status == "reached"
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 and "refused: this monitor shows another run (demo)" in lines[0], lines


def test_a_paused_run_plays_on_once_every_page_has_gone(start_monitor):
    import threading

    from websockets.sync.client import connect

    _, _, port = start_monitor()
    done: list = []
    with connect(f"ws://127.0.0.1:{port}/ws", max_size=1 << 24) as page:
        assert json.loads(page.recv(timeout=30))["type"] == "hello"
        feed = MonitorFeed(str(port), speed=20.0)
        run = threading.Thread(
            target=lambda: done.append(
                navigate(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3), observers=[feed])
            )
        )
        run.start()
        while json.loads(page.recv(timeout=60))["type"] != "frame":
            pass
        page.send('{"type": "pause"}')
        while json.loads(page.recv(timeout=60)) != {"type": "ok", "command": "pause"}:
            pass
        wait_until(lambda: not feed.playing, 10, "the feed to take the pause")
        assert run.is_alive()
    run.join(timeout=120)  # the page has gone: the run plays on to its end
    assert not run.is_alive() and done[0].status == "reached"


# -- feeds in this process ---------------------------------------------------------------------
def test_an_unreachable_monitor_is_noted_once_and_the_run_goes_on(capsys):
    feed = MonitorFeed(str(free_port()))
    res = navigate(CORRIDOR, (1, 4), (28, 4), dpp.DPlusPlus(3), observers=[feed])
    assert res.status == "reached"
    err = capsys.readouterr().err
    assert err.count("monitor at 127.0.0.1") == 1 and "the run goes on" in err


# -- the command line -------------------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_monitor_prints_its_url_first_and_stops_cleanly(start_monitor, sig):
    import urllib.request

    p, url, _ = start_monitor()
    with urllib.request.urlopen(url, timeout=10) as r:
        assert b"dpp monitor" in r.read()
    p.send_signal(sig)
    assert p.wait(timeout=20) == 0
    assert "Traceback" not in p.stderr.read()


def test_monitor_bad_input_is_one_line_exit_2(procs):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        busy = s.getsockname()[1]
        r = run_dpp("monitor", "--port", str(busy), timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot listen" in r.stderr
    r = run_dpp("monitor", "--port", "70000", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    r = run_dpp("monitor", "--host", "no such host.invalid", "--port", "0", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    r = run_dpp("navigate", "--scenario", "paper-dynamic", "--monitor", "host:port", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--monitor" in r.stderr


def test_a_monitor_that_goes_away_does_not_stop_navigate(procs, start_monitor):
    p, _, port = start_monitor()
    # 10 cycles/s: the run outlasts the monitor
    nav = spawn_dpp(
        *U_TRAP_RUN, "--robot", "diffdrive", "--json", "--monitor", str(port), "--cycle-ms", "100"
    )
    procs.append(nav)
    # the monitor has the run (a page sees a frame of it) before it goes away
    _page_messages(port, lambda m: m["type"] == "frame")
    p.terminate()
    out, err = nav.communicate(timeout=300)
    assert nav.returncode == 0, err
    assert json.loads(out)["status"] == "reached"
    assert err.count("monitor at 127.0.0.1") == 1 and "the run goes on" in err
    assert "connection lost" in err and "cannot connect" not in err


def test_without_the_extra_the_monitor_is_one_line_naming_it(monkeypatch, capsys):
    import importlib.util

    from dplusplus.cli import main

    real = importlib.util.find_spec
    hidden = ("uvicorn", "websockets")  # the server's; a run feeding a monitor needs websockets only
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name in hidden else real(name, *a)
    )
    assert main(["monitor", "--port", "0"]) == 2
    assert main(["navigate", str(U_TRAP), "--start", "24,24", "--goal", "24,3", "--monitor", "8765"]) == 2
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 2, err
    assert lines[0].startswith("dpp: error: monitor needs the monitor extra (uvicorn, websockets are")
    assert lines[1].startswith("dpp: error: navigate --monitor needs the monitor extra (websockets is")
    assert all("pip install -e '.[monitor]'" in line for line in lines)


def _page_messages(port: int, until, timeout: float = 300.0, connected=None) -> list[dict]:
    """What a page connected to the monitor on ``port`` receives, until ``until(msg)``.

    ``connected`` (a threading.Event) is set once the page is connected.
    """
    from websockets.sync.client import connect

    got = []
    with connect(f"ws://127.0.0.1:{port}/ws", max_size=1 << 24) as ws:
        if connected is not None:
            connected.set()
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got.append(json.loads(ws.recv(timeout=end - time.monotonic())))
            if until(got[-1]):
                return got
    raise AssertionError(f"no end after {len(got)} messages")


@pytest.mark.slow
def test_navigate_monitor_changes_nothing_in_the_run(start_monitor):
    import threading

    _, _, port = start_monitor()
    seen: list[dict] = []
    ready = threading.Event()
    page = threading.Thread(
        target=lambda: seen.extend(
            _page_messages(port, lambda m: m["type"] == "frame" and m["status"] != "running", connected=ready)
        )
    )
    page.start()
    assert ready.wait(timeout=60)
    args = (*U_TRAP_RUN, "--range", "5", "--json")
    fed = run_dpp(*args, "--monitor", str(port), timeout=300)
    page.join(timeout=300)
    plain = run_dpp(*args, timeout=300)
    assert fed.returncode == plain.returncode == 0, fed.stderr
    a, b = json.loads(fed.stdout), json.loads(plain.stdout)
    for key in ("trajectory", "length", "expanded_total", "status"):
        assert a[key] == b[key]
    frames = [m for m in seen if m["type"] == "frame"]
    assert [m["type"] for m in seen[:2]] == ["hello", "run"] and seen[1]["mode"] == "navigate"
    assert len(frames) == a["steps"] + 1 and frames[-1]["robot"] == [24, 3]


@pytest.mark.slow
def test_drive_monitor_shows_the_robot_and_its_link(procs, start_monitor):
    import threading

    fast = ("--turn-s", "0.05", "--forward-s", "0.05", "--listen=127.0.0.1:0")
    _robot, line = start_robot_sim(procs, *robot_sim_argv(*fast), timeout=120)
    _, _, port = start_monitor()
    seen: list[dict] = []
    ready = threading.Event()
    page = threading.Thread(
        target=lambda: seen.extend(
            _page_messages(port, lambda m: m["type"] == "frame" and m["status"] != "running", connected=ready)
        )
    )
    page.start()
    assert ready.wait(timeout=60)
    d = run_dpp(*drive_argv(line, "--monitor", str(port)), timeout=300)
    page.join(timeout=300)
    assert d.returncode == 0, d.stderr
    got = json.loads(d.stdout)
    run = next(m for m in seen if m["type"] == "run")
    frames = [m for m in seen if m["type"] == "frame"]
    assert run["mode"] == "drive" and run["truth"] is None and run["controls"] == []
    assert frames[-1]["status"] == "reached" and frames[-1]["robot"] == got["trajectory"][-1]
    assert frames[-1]["link"]["frames_sent"] > 0
    assert len(frames[-1]["beams"]) == 6
    assert any(hit for m in frames for _, _, hit in m["beams"])  # the ranges the robot sent
    # the host's evidence: whole in tiles at the start, then the cells that changed
    assert any(m["type"] == "tiles" and m["layer"] == "evidence" for m in seen)
    assert all(isinstance(m["evidence"], list) for m in frames)
    assert any(level >= 4 for m in frames for _, _, level in m["evidence"])


@pytest.mark.slow
def test_a_recording_replays_with_a_slider(tmp_path):
    needs_extra("record", "mcap", "rosbags")
    from starlette.testclient import TestClient

    from dplusplus.monitor.replay import Replay
    from dplusplus.monitor.server import Hub, ReplaySource, create_app

    run = tmp_path / "run.mcap"
    r = run_dpp(
        *U_TRAP_RUN,
        "--range",
        "5",
        "--sensor",
        "ir",
        "--json",
        "--record",
        str(run),
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    replay = Replay.open(run)
    assert replay.run["type"] == "run" and replay.run["range"] == 5 and replay.run["truth"] == "tiles"
    hub = Hub(None)
    with (
        TestClient(create_app(hub, ReplaySource(hub, replay))) as client,
        client.websocket_connect("/ws") as ws,
    ):
        start = _until(ws, "frame")
        assert start["index"] == 0 and start["robot"] == [24, 24]
        ws.send_text(json.dumps({"type": "seek", "index": 10**6}))  # past the end: the last frame
        last = _until(ws, "frame", status="reached")
        assert last["robot"] == result["trajectory"][-1] and last["trail"] == result["trajectory"]
        assert last["length"] == pytest.approx(result["length"])
        ws.send_text(json.dumps({"type": "seek", "index": 3}))
        assert _until(ws, "frame")["index"] == 3
        ws.send_text(json.dumps({"type": "obstacle", "cell": [1, 1]}))
        assert "does not apply" in _until(ws, "error")["error"]
        ws.send_text(json.dumps({"type": "play"}))
        assert _until(ws, "frame")["index"] == 4
    r = run_dpp("monitor", str(tmp_path / "missing.mcap"), "--port", "0", timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


# -- pages that leave, messages that are too deep, feeds that lie ------------------------------
def _frames_until(ws, n: int, timeout: float = 120.0) -> list[int]:
    """The indexes of the next ``n`` frames a page gets (a demo runs again after each end)."""
    got: list[int] = []
    end = time.monotonic() + timeout
    while len(got) < n:
        msg = json.loads(ws.recv(timeout=max(0.1, end - time.monotonic())))
        if msg["type"] == "frame":
            got.append(msg["index"])
    return got


@pytest.mark.parametrize("how", ["close", "drop"])
def test_pages_that_leave_mid_run_do_not_stop_the_demo_for_the_others(start_monitor, how):
    from websockets.sync.client import connect

    p, _, port = start_monitor("--demo")
    with ExitStack() as stack:
        # Each page closes when the block ends; closing one already closed or cut is a no-op.
        url = f"ws://127.0.0.1:{port}/ws"
        pages = [stack.enter_context(connect(url, max_size=1 << 24)) for _ in range(10)]
        for ws in pages:
            _frames_until(ws, 1, timeout=300)  # a fresh checkout compiles the kernels first
        for ws in pages[:8]:  # leave while frames flow: a close handshake, or the socket just cut
            if how == "close":
                ws.close()
            else:
                ws.socket.shutdown(socket.SHUT_RDWR)
                ws.socket.close()
        time.sleep(1.0)
        for ws in pages[8:]:  # the demo goes on for the two left: many more frames
            assert len(_frames_until(ws, 60)) == 60
        with connect(url, max_size=1 << 24) as late:  # and a new page is served
            assert len(_frames_until(late, 5)) == 5
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=20) == 0
    err = p.stderr.read()
    assert err.count("a page left") >= 8 and "Traceback" not in err, err


def test_pages_that_leave_do_not_drop_a_live_feed(procs, start_monitor, request):
    from websockets.sync.client import connect

    _p, _, port = start_monitor()
    stack = ExitStack()
    request.addfinalizer(stack.close)  # the pages close at the end, the test passed or not
    url = f"ws://127.0.0.1:{port}/ws"
    pages = [stack.enter_context(connect(url, max_size=1 << 24)) for _ in range(10)]
    for ws in pages:
        assert json.loads(ws.recv(timeout=30))["type"] == "hello"
    nav = spawn_dpp(*U_TRAP_RUN, "--range", "5", "--json", "--monitor", str(port))
    procs.append(nav)
    for ws in pages:
        _frames_until(ws, 3, timeout=300)
    for ws in pages[:8]:
        ws.socket.shutdown(socket.SHUT_RDWR)
        ws.socket.close()
    out, err = nav.communicate(timeout=300)
    assert nav.returncode == 0 and "monitor" not in err, err  # the feed was never dropped
    result = json.loads(out)
    for ws in pages[8:]:  # the two pages left saw the run to its end
        last = None
        while True:
            msg = json.loads(ws.recv(timeout=60))
            if msg["type"] == "frame":
                last = msg
            if msg["type"] == "feed_closed":
                break
        assert last is not None and last["status"] == "reached"
        assert last["robot"] == result["trajectory"][-1]
        ws.close()


def test_a_message_nested_too_deep_closes_that_connection_only(caplog):
    from starlette.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from dplusplus.monitor.server import MAX_DEPTH, Hub, create_app

    caplog.set_level("INFO", logger="dplusplus.monitor")
    deep = "[" * 5000 + "]" * 5000
    page_deep = '{"type": "play", "x": ' + "[" * 1500 + "]" * 1500 + "}"  # within the 4096 bytes
    with TestClient(create_app(Hub(None))) as client, client.websocket_connect("/ws") as page:
        assert page.receive_json()["type"] == "hello"
        with client.websocket_connect("/feed") as feed:
            assert feed.receive_json()["type"] == "pages"
            feed.send_text(json.dumps(_RUN))
            assert _until(page, "run")["width"] == 4
            feed.send_text('{"type": "frame", "robot": [0, 0], "x": ' + deep + "}")
            with pytest.raises(WebSocketDisconnect) as e:
                feed.receive_json()
            assert e.value.code == 1008 and "too deep" in e.value.reason
        assert _until(page, "feed_closed")
        page.send_text(deep)
        assert "too large" in _until(page, "error")["error"]  # bounded by size first
        page.send_text('{"type": "play", "x": ' + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1) + "}")
        with pytest.raises(WebSocketDisconnect) as e:
            _until(page, "error")
        assert e.value.code == 1008
        with client.websocket_connect("/ws") as other:  # the server goes on
            assert other.receive_json()["type"] == "hello"
            other.send_text(page_deep)
            with pytest.raises(WebSocketDisconnect):
                _until(other, "error")
    assert "RecursionError" not in caplog.text and "Traceback" not in caplog.text
    assert "nested too deep" in caplog.text


@pytest.mark.parametrize(
    ("frame", "what"),
    [
        ({"goal": [500, 500]}, "outside the 10x5 map"),
        ({"path": "a path"}, "list of cells"),
        ({"path": [[0, 0], [10, 0]]}, "outside the 10x5 map"),
        ({"window": {"x0": 0}}, "four integers"),
        ({"window": [0, 0, 3]}, "four integers"),
        ({"select": [[1, 1, 1]]}, "not 2 integers"),
        ({"waypoint": [3, 9]}, "outside"),
        ({"beams": [[0, 1]]}, "direction, length, hit"),
        ({"compute": {"last": [1]}}, "numbers"),
        ({"link": "lost"}, "counters"),
        ({"status": "x" * 600}, "short text"),
        ({"t": float("inf")}, "a number"),
        ({"index": -1}, ">= 0"),
        ({"robot": None}, "[x, y]"),
        ({"evidence": "grey"}, "list of \\[x, y, level\\]"),
        ({"evidence": [[1, 1]]}, "not 3 integers"),
        ({"evidence": [[1, 1, 0.5]]}, "not 3 integers"),
        ({"evidence": [[10, 0, 4]]}, "outside the 10x5 map"),
        ({"evidence": [[1, 1, 41]]}, "not in -15..40"),
        ({"evidence": [[1, 1, -16]]}, "not in -15..40"),
        ({"estimate": [1.5, 1.5]}, "three numbers"),
        ({"estimate": [1.5, "1.5", 0.0]}, "three numbers"),
        ({"true_pose": [1.5, 1.5, float("nan")]}, "three numbers"),
        ({"true_pose": [1.5, 1.5, True]}, "three numbers"),
        ({"estimate": [21.0, 1.5, 0.0]}, "far off the 10x5 map"),
        ({"estimate": [1.5, -5.5, 0.0]}, "far off the 10x5 map"),
    ],
)
def test_a_feed_frame_that_does_not_fit_the_run_is_refused(frame, what):
    from dplusplus.monitor.server import parse_feed_message

    good = {"type": "frame", "index": 1, "robot": [1, 1], "goal": [9, 4], "path": [[1, 1], [9, 4]]}
    assert parse_feed_message(json.dumps(good), (10, 5)) == good
    for evidence in (None, [], [[0, 0, -15], [9, 4, 40], [3, 2, 0]]):
        ok = {**good, "evidence": evidence}
        assert parse_feed_message(json.dumps(ok), (10, 5)) == ok
    for pose in (None, [1.25, 1.75, -90.0], [-0.4, 5.2, 179.5], [20.0, -5.0, 0]):  # a drifted estimate too
        ok = {**good, "true_pose": [1.5, 1.5, 0.0], "estimate": pose}
        assert parse_feed_message(json.dumps(ok), (10, 5)) == ok
    with pytest.raises(InputError, match=what):
        parse_feed_message(json.dumps({**good, **frame}), (10, 5))


def test_a_refused_feed_frame_reaches_no_page():
    from starlette.testclient import TestClient

    from dplusplus.monitor.server import Hub, create_app

    run = {**_RUN, "width": 10, "height": 5, "truth": "tiles", "goal": [9, 4]}
    with TestClient(create_app(Hub(None))) as client, client.websocket_connect("/ws") as page:
        page.receive_json()
        with client.websocket_connect("/feed") as feed:
            feed.receive_json()
            feed.send_text(json.dumps(run))
            for bad in ({"goal": [500, 500]}, {"path": "a path"}, {"window": {"x0": 1}}):
                feed.send_text(json.dumps({"type": "frame", "index": 1, "robot": [0, 0], **bad}))
                assert feed.receive_json()["type"] == "error"
            feed.send_text(json.dumps({"type": "frame", "index": 2, "robot": [1, 0]}))
        seen = []
        while (msg := page.receive_json())["type"] != "feed_closed":
            seen.append(msg)
    frames = [m for m in seen if m["type"] == "frame"]
    assert [m["index"] for m in frames] == [2]  # only the good one


# -- the host's occupancy evidence ---------------------------------------------------------------
def test_the_host_s_evidence_goes_out_as_levels_and_adds_up_on_the_page_side():
    """A ``dpp drive`` run's frames, encoded, validated as a feed's and applied: the picture's
    evidence levels are the host's after every frame, and a late page's snapshot has them."""
    from dplusplus.monitor.server import parse_feed_message
    from dplusplus.navigation.frames import evidence_levels

    encoder, picture = FrameEncoder(truth=False), RunPicture()
    counts = {"tiles": 0, "listed": 0}

    def feed(view, frame):
        msgs = encoder.run_messages(view, "drive") if frame.index == 0 else []
        for sent in [*msgs, *encoder.frame_messages(view, frame)]:
            msg = parse_feed_message(json.dumps(sent), picture.size)
            counts["tiles"] += msg["type"] == "tiles" and msg["layer"] == "evidence"
            counts["listed"] += len(msg.get("evidence") or [])
            picture.apply(msg)
        assert np.array_equal(picture.evidence, evidence_levels(host.occupancy.log_odds))

    host = maze_host(feed)
    r = host.run()
    assert r.status == "reached" and counts["tiles"] == 1 and counts["listed"] > 0
    levels = picture.evidence
    # the page's three states are the evidence's thresholds: a wall's grey is the darker
    assert (levels[picture.knowledge == BLOCKED] >= 4).all() and (
        levels[picture.knowledge == FREE] <= -4
    ).all()
    assert (picture.knowledge == BLOCKED).any() and (picture.knowledge == FREE).any()
    late = RunPicture()
    for msg in picture.snapshot():
        late.apply(parse_feed_message(json.dumps(msg), late.size))
    assert np.array_equal(late.evidence, levels)


def test_a_simulation_without_a_host_has_no_evidence():
    encoder, picture = FrameEncoder(), RunPicture()
    sent: list[dict] = []

    def feed(view, frame):
        assert view.evidence() is None and frame.evidence is None
        msgs = encoder.run_messages(view, "navigate") if frame.index == 0 else []
        for msg in [*msgs, *encoder.frame_messages(view, frame)]:
            sent.append(msg)
            picture.apply(msg)

    r = navigate(Grid.empty(12, 6), (1, 2), (10, 2), dpp.DPlusPlus(3), observers=[feed])
    assert r.status == "reached" and sent
    assert all(m.get("evidence") is None for m in sent if m["type"] == "frame")
    assert not any(m["type"] == "tiles" and m["layer"] == "evidence" for m in sent)
    assert picture.evidence is None


def test_the_true_pose_and_the_estimate_go_out_when_the_body_knows_both():
    """A body that tells both poses: each frame's message carries them as the body gave them,
    they pass the feed's check, and a late page's snapshot has the last ones."""
    from dplusplus.monitor.server import parse_feed_message

    encoder, picture = FrameEncoder(truth=False), RunPicture()
    told: list[tuple] = []
    sent: list[dict] = []

    def poses(body):  # an estimate a little off the truth, more so as the robot goes on
        yaw = {"E": 0.0, "N": 90.0, "W": 180.0, "S": -90.0}[body.heading.name]
        true = (body.x + 0.5, body.y + 0.5, yaw)
        told.append((true, (true[0] + 0.01 * len(told), true[1] - 0.02, yaw + 1.5)))
        return told[-1]

    def feed(view, frame):
        msgs = encoder.run_messages(view, "drive") if frame.index == 0 else []
        for out in [*msgs, *encoder.frame_messages(view, frame)]:
            msg = parse_feed_message(json.dumps(out), picture.size)
            picture.apply(msg)
            if msg["type"] == "frame":
                sent.append(msg)

    host = maze_host(feed, poses=poses)
    assert host.run().status == "reached"
    assert len(sent) == len(told) > 2
    for msg, (true, est) in zip(sent, told):
        assert msg["true_pose"] == pytest.approx(list(true), abs=1e-4)
        assert msg["estimate"] == pytest.approx(list(est), abs=1e-4)
        assert msg["true_pose"][:2] == [msg["robot"][0] + 0.5, msg["robot"][1] + 0.5]
    late = picture.snapshot()[-1]
    assert late["estimate"] == sent[-1]["estimate"] and late["true_pose"] == sent[-1]["true_pose"]
    # a robot over a line tells only its own pose: none of the two
    plain: list[dict] = []
    maze_host(lambda v, f: plain.extend(FrameEncoder(truth=False).frame_messages(v, f))).run()
    frames = [m for m in plain if m["type"] == "frame"]
    assert frames and all(m["true_pose"] is None and m["estimate"] is None for m in frames)


# -- maps as tiles -------------------------------------------------------------------------------
def test_a_4096_map_goes_out_in_tiles_under_the_frame_limit():
    from dplusplus.monitor.encode import tile_messages

    rng = np.random.default_rng(0)
    state = rng.integers(0, 3, size=(4096, 4096), dtype=np.uint8)  # as incompressible as maps get
    tiles = tile_messages("truth", state)
    sizes = [len(json.dumps(t)) for t in tiles]
    assert max(sizes) < (1 << 20) // 2
    back = np.vstack([decode_tile(json.loads(json.dumps(t)), (4096, 4096)) for t in tiles])
    assert np.array_equal(back, state)
    maze = np.zeros((4096, 4096), dtype=np.uint8)
    maze[::8] = 1
    assert sum(len(json.dumps(t)) for t in tile_messages("truth", maze)) < 200_000  # a map's runs


@pytest.mark.parametrize(
    ("change", "what"),
    [
        ({"layer": "secret"}, "layer"),
        ({"y": 3}, "band of rows"),
        ({"rows": 0}, "band of rows"),
        ({"data": "!!!"}, "bad data"),
        ({"data": 5}, "base64"),
    ],
)
def test_bad_tiles_are_refused(change, what):
    from dplusplus.monitor.encode import tile_messages

    good = tile_messages("knowledge", np.full((4, 6), UNKNOWN, dtype=np.uint8))[0]
    assert decode_tile(good, (6, 4)).shape == (4, 6)
    with pytest.raises(InputError, match=what):
        decode_tile({**good, **change}, (6, 4))


def test_tiles_hold_exactly_their_rows_and_values():
    import base64
    import zlib

    def tile(raw: bytes, layer: str = "knowledge") -> dict:
        return {
            "type": "tiles",
            "layer": layer,
            "y": 0,
            "rows": 2,
            "data": base64.b64encode(zlib.compress(raw)).decode(),
        }

    assert decode_tile(tile(bytes(8)), (4, 2)).sum() == 0
    for raw, what in [
        (bytes(7), "2 rows of 4"),
        (bytes(10**7), "2 rows of 4"),  # a bomb: not inflated past the 8 bytes wanted
        (bytes([3] * 8), "value above 2"),
    ]:
        with pytest.raises(InputError, match=what):
            decode_tile(tile(raw), (4, 2))
    with pytest.raises(InputError, match="value above 1"):
        decode_tile(tile(bytes([2] * 8), "old"), (4, 2))
    assert decode_tile(tile(bytes([55] * 8), "evidence"), (4, 2)).max() == 55
    with pytest.raises(InputError, match="evidence cell value above 55"):
        decode_tile(tile(bytes([56] * 8), "evidence"), (4, 2))


def test_a_frame_with_a_huge_change_sends_tiles_instead():
    from dplusplus.monitor.encode import MAX_LIST_CELLS

    grid = Grid.empty(300, 200)
    enc, picture = FrameEncoder(SIM_CONTROLS), RunPicture()
    seen: list[list[dict]] = []

    def observe(sim, f):
        if f.index == 0:
            for msg in enc.run_messages(sim, "test"):
                picture.apply(msg)
        msgs = enc.frame_messages(sim, f)
        seen.append(msgs)
        for msg in msgs:
            picture.apply(json.loads(json.dumps(msg)))

    res = navigate(grid, (1, 1), (298, 198), dpp.DPlusPlus(3), known_map=True, observers=[observe])
    assert res.status == "reached" and grid.width * grid.height > MAX_LIST_CELLS
    assert [m["layer"] for m in seen[0][:-1]] == ["knowledge"]  # the whole known map, as tiles
    assert all(len(m["changed"]) <= MAX_LIST_CELLS for ms in seen for m in ms if m["type"] == "frame")
    assert np.array_equal(picture.knowledge, res.knowledge)
    assert np.array_equal(picture.old, res.old_mask)


# -- replaying a recording -----------------------------------------------------------------------
def test_a_fifo_or_a_directory_is_not_a_recording(tmp_path):
    import os

    fifo = tmp_path / "run.mcap"
    os.mkfifo(fifo)
    for path, what in [(fifo, "FIFO"), (tmp_path, "directory"), ("/dev/zero", "device")]:
        r = run_dpp("monitor", str(path), "--port", "0", timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and what in r.stderr, r.stderr


def test_a_replay_seeks_from_its_checkpoints_as_it_plays(tmp_path, monkeypatch):
    needs_extra("record", "mcap", "rosbags")
    from dplusplus.monitor import replay as replay_mod
    from dplusplus.ros import Recorder, read_frames

    path = tmp_path / "run.mcap"
    state = np.zeros((9, 30), dtype=np.uint8)
    state[1, 1:28] = BLOCKED  # a wall to go round: the robot finds it, OLD cells grow
    maze = Grid(state)
    with Recorder(path) as rec:
        res = navigate(maze, (1, 4), (28, 0), dpp.DPlusPlus(3), observers=[rec])
        rec.finish(res.status)
    frames = list(read_frames(path))
    monkeypatch.setattr(replay_mod, "CHECKPOINT_EVERY", 2)
    monkeypatch.setattr(replay_mod, "CHECKPOINT_BYTES", 1)  # thinned at every chance
    replay = replay_mod.Replay.open(path)
    assert replay.frames == len(frames) > 8 and replay.every > 2 and len(replay.checkpoints) == 2
    assert replay.run["start"] == [1, 4] and replay.run["truth"] == "tiles"
    played, _ = replay.seek(0)
    for i in range(len(frames)):
        if i:
            for msg in replay.next():
                played.apply(json.loads(json.dumps(msg)))
        if i % 3 == 0 or i == len(frames) - 1:
            pos = replay.pos
            sought, messages = replay.seek(i)
            late = RunPicture()
            for msg in messages:
                late.apply(json.loads(json.dumps(msg)))
            for picture in (played, sought, late):
                assert np.array_equal(picture.knowledge, np.array(frames[i]["knowledge"])), i
                assert np.array_equal(picture.truth, np.array(frames[i]["true_map"]))
                assert (
                    picture.trail == frames[i]["trajectory"] and picture.last["robot"] == frames[i]["robot"]
                )
                assert sorted(map(list, np.argwhere(picture.old)[:, ::-1].tolist())) == sorted(
                    frames[i]["old"]
                )
            assert pos == i == replay.pos
    assert replay.next() is None and played.last["status"] == "reached"
    replay.close()


def test_a_replay_shows_the_recorded_evidence_and_poses(tmp_path, monkeypatch):
    """A recorded ``dpp drive`` run replayed: played on and sought (from thinned checkpoints)
    the picture's evidence levels are the host's at that frame, and each frame carries the
    body's two poses; a late page's messages draw the same."""
    needs_extra("record", "mcap", "rosbags")
    from dplusplus.monitor import replay as replay_mod
    from dplusplus.navigation.frames import evidence_levels
    from dplusplus.ros import Recorder
    from helpers import drifting_poses

    path = tmp_path / "drive.mcap"
    seen: list[tuple] = []
    with Recorder(path, true_map=False) as rec:
        host = maze_host(
            rec,
            lambda view, f: seen.append((evidence_levels(view.evidence()), f.estimate)),
            poses=drifting_poses,
        )
        res = host.run()
        rec.finish(res.status)
    monkeypatch.setattr(replay_mod, "CHECKPOINT_EVERY", 2)
    replay = replay_mod.Replay.open(path)
    assert replay.frames == len(seen) > 4 and len(replay.checkpoints) > 1
    played, first = replay.seek(0)
    assert any(m["type"] == "tiles" and m["layer"] == "evidence" for m in first)
    for i, (levels, est) in enumerate(seen):
        if i:
            msgs = replay.next()
            assert msgs is not None and msgs[-1]["estimate"] == pytest.approx(list(est))
            for msg in msgs:
                played.apply(json.loads(json.dumps(msg)))
        assert np.array_equal(played.evidence, levels), i
        if i % 3 == 1 or i == len(seen) - 1:
            sought, messages = replay.seek(i)
            late = RunPicture()
            for msg in messages:
                late.apply(json.loads(json.dumps(msg)))
            for picture in (sought, late):
                assert np.array_equal(picture.evidence, levels), i
                assert picture.last["estimate"] == pytest.approx(list(est))
    assert replay.next() is None and played.last["status"] == "reached"
    replay.close()
