"""dpp monitor in a real browser: Playwright driving Debian's Chromium, headless.

Never ``playwright install``: the browser is /usr/bin/chromium (apt).  The
tests start ``dpp monitor`` as a child process on a free port.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from helpers import U_TRAP_RUN, needs_extra, run_dpp

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ROBOT_RGB = (214, 39, 40)  # monitor.js COLOURS.robot, #d62728
FIRST_FRAME_MS = 240_000  # a fresh checkout compiles the kernels first

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is missing"),
]
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="needs the test extra (playwright is not installed)"
)
needs_extra("monitor")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    with sync_api.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=str(CHROMIUM),
            headless=True,
            args=FLAGS,
            viewport={"width": 1100, "height": 720},
        )
        yield context
        context.close()


@pytest.fixture
def page(browser):
    pg = browser.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    pg.close()
    assert not errors, errors  # no JavaScript errors on the page


@pytest.fixture
def demo(start_monitor, page):
    _, url, _ = start_monitor("--demo")
    page.goto(url)
    page.wait_for_function("window.dppMonitor && dppMonitor.state.frame", timeout=FIRST_FRAME_MS)
    return page


def state(page, expr: str):
    return page.evaluate(f"(() => {{ const S = dppMonitor.state; return {expr}; }})()")


def wait(page, expr: str, timeout: float = 60_000) -> None:
    page.wait_for_function(f"(() => {{ const S = dppMonitor.state; return {expr}; }})()", timeout=timeout)


def fresh_paused_run(page) -> None:
    """Restart the demo and pause it at once; then step until D++ has a path a few cells long."""
    page.evaluate("window.__before = dppMonitor.state.run")
    page.click("#restart")
    page.click("#pause")
    wait(page, "S.run !== window.__before && S.frame !== null", FIRST_FRAME_MS)
    for _ in range(50):
        if state(page, "S.frame.index >= 1 && S.frame.path !== null && S.frame.path.length >= 5"):
            return
        index = state(page, "S.frame.index")
        page.click("#stepbtn")
        wait(page, f"S.frame.index > {index}")
    raise AssertionError("no path of 5 cells")


@pytest.mark.slow
def test_the_page_loads_and_the_demo_reaches_the_goal(demo):
    page = demo
    assert "demo: u_trap.txt 48x40, dpp R=5" in page.inner_text("#run-name")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=120_000)
    assert state(page, "S.frame.robot") == state(page, "S.run.goal")
    assert float(page.inner_text("#length")) > 21  # the way out of the U
    assert page.inner_text("#compute-median").endswith("s") and page.inner_text("#compute-p99").endswith("s")


@pytest.mark.slow
def test_a_click_on_the_path_adds_an_obstacle_and_the_robot_goes_round(demo):
    page = demo
    fresh_paused_run(page)
    path = state(page, "S.frame.path")
    goal = state(page, "S.run.goal")
    x, y = next(c for c in path[3:] if c != goal)
    w = state(page, "S.run.width")
    assert state(page, f"S.truth[{y * w + x}]") == 0
    pos = page.evaluate(f"dppMonitor.cellCentre({x}, {y})")
    page.mouse.click(pos["x"], pos["y"])
    wait(page, f"S.truth[{y * w + x}] === 1")  # the true map changed at once, while paused
    index = state(page, "S.frame.index")
    page.click("#stepbtn")
    wait(page, f"S.frame.index > {index}")
    new_path = state(page, "S.frame.path")
    assert new_path != path and [x, y] not in new_path  # the robot saw it and planned round it
    assert state(page, f"S.know[{y * w + x}]") == 1
    page.click("#play")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=120_000)
    assert [x, y] not in state(page, "S.trail")


def test_the_screenshot_shows_the_robot_at_its_cell(demo):
    from PIL import Image

    page = demo
    fresh_paused_run(page)
    wait(page, "S.drawn === S.frame")  # the canvas is painted at the next screen frame
    (rx, ry), cs = state(page, "S.frame.robot"), state(page, "S.cs")
    shot = Image.open(io.BytesIO(page.locator("#map").screenshot())).convert("RGB")
    assert shot.size == (48 * cs + 2, 40 * cs + 2)  # the canvas and its 1-pixel border
    shot = shot.crop((1, 1, 48 * cs + 1, 40 * cs + 1))
    centre = shot.getpixel((int((rx + 0.5) * cs), int((ry + 0.5) * cs)))
    assert all(abs(a - b) <= 12 for a, b in zip(centre, ROBOT_RGB)), centre
    # and not elsewhere: the robot's colour is nowhere else on the map but the robot's cell
    pixels = np.asarray(shot).astype(int)
    ys, xs = np.nonzero((np.abs(pixels - ROBOT_RGB) <= 12).all(axis=2))
    assert len(xs) and (np.abs(xs // cs - rx) <= 1).all() and (np.abs(ys // cs - ry) <= 1).all()


@pytest.mark.slow
def test_bad_websocket_messages_get_errors_and_the_page_still_works(demo):
    page = demo
    fresh_paused_run(page)
    bad = [
        "{oops",
        json.dumps({"type": "warp"}),
        json.dumps({"type": "obstacle", "cell": [48, 40]}),
        json.dumps({"type": "play", "pad": "x" * 100_000}),
        json.dumps({"type": "goal", "cell": ["a", 1]}),
    ]
    for text in bad:
        page.evaluate("t => dppMonitor.send(t)", text)
    wait(page, f"S.errors.length >= {len(bad)}")
    errors = state(page, "S.errors")
    for what in (
        "malformed JSON",
        "unknown message type",
        "outside the 48x40 map",
        "too large",
        "two integers",
    ):
        assert any(what in e for e in errors), (what, errors)
    assert page.inner_text("#errors") == errors[-1]
    assert state(page, "S.frame.status") == "running"  # still paused where it was: nothing moved it
    index = state(page, "S.frame.index")
    page.click("#stepbtn")
    wait(page, f"S.frame.index === {index + 1}")
    page.click("#play")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=120_000)


@pytest.mark.slow
def test_navigate_feeds_a_running_monitor(start_monitor, page):
    _, url, port = start_monitor()
    page.goto(url)
    page.wait_for_function("document.getElementById('conn').textContent === 'connected'", timeout=30_000)
    nav = run_dpp(
        *U_TRAP_RUN,
        "--range",
        "5",
        "--sensor",
        "ir",
        "--json",
        "--monitor",
        str(port),
        timeout=600,
    )
    assert nav.returncode == 0, nav.stderr
    result = json.loads(nav.stdout)
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=60_000)
    assert page.inner_text("#run-name").startswith("navigate: u_trap.txt 48x40, dpp R=5")
    assert state(page, "S.trail") == result["trajectory"]
    assert state(page, "S.frame.beams.length") == 6  # the paper's six IR sensors
    assert float(page.inner_text("#length")) == pytest.approx(result["length"], abs=0.01)


@pytest.mark.slow
def test_a_recording_replays_to_the_runs_last_pose(start_monitor, page, tmp_path):
    needs_extra("record", "mcap", "rosbags")
    run = tmp_path / "run.mcap"
    nav = run_dpp(
        *U_TRAP_RUN,
        "--range",
        "5",
        "--json",
        "--record",
        str(run),
        timeout=600,
    )
    assert nav.returncode == 0, nav.stderr
    result = json.loads(nav.stdout)
    _, url, _ = start_monitor(str(run))
    page.goto(url)
    page.wait_for_function("window.dppMonitor && dppMonitor.state.frame", timeout=FIRST_FRAME_MS)
    assert page.is_visible("#seek") and state(page, "S.frame.index") == 0
    page.evaluate("""() => { const s = document.getElementById('seek');
                             s.value = s.max; s.dispatchEvent(new Event('input')); }""")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=60_000)
    assert state(page, "S.frame.robot") == result["trajectory"][-1]
    assert state(page, "S.trail") == result["trajectory"]
    assert page.inner_text("#seek-label").startswith(f"{state(page, 'S.frame.index')} / ")


def test_a_shift_click_moves_the_goal_and_the_robot_goes_there(demo):
    page = demo
    fresh_paused_run(page)
    goal = [40, 35]
    pos = page.evaluate(f"dppMonitor.cellCentre({goal[0]}, {goal[1]})")
    page.keyboard.down("Shift")
    page.mouse.click(pos["x"], pos["y"])
    page.keyboard.up("Shift")
    wait(page, f"S.run.goal[0] === {goal[0]} && S.run.goal[1] === {goal[1]}")
    page.click("#play")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=120_000)
    assert state(page, "S.frame.robot") == goal


def test_a_run_that_takes_no_edits_sends_no_clicks(start_monitor, page):
    from websockets.sync.client import connect

    _, _, port = start_monitor()
    with connect(f"ws://127.0.0.1:{port}/feed") as feed:
        assert json.loads(feed.recv(timeout=30))["type"] == "pages"
        feed.send(
            json.dumps(
                {
                    "type": "run",
                    "mode": "navigate",
                    "width": 6,
                    "height": 4,
                    "name": "x",
                    "truth": ["000000"] * 4,
                    "start": [0, 0],
                    "goal": [5, 3],
                    "planner": "dpp",
                    "range": 3,
                    "connectivity": 4,
                    "speed": None,
                    "controls": ["play", "pause", "step", "speed"],
                }
            )
        )  # a robot's world
        feed.send(
            json.dumps(
                {
                    "type": "frame",
                    "index": 0,
                    "t": 0.0,
                    "status": "running",
                    "robot": [0, 0],
                    "heading": 0.0,
                    "goal": [5, 3],
                    "changed": [],
                    "truth": [],
                    "old": None,
                    "old_reset": False,
                    "path": None,
                    "window": None,
                    "select": None,
                    "waypoint": None,
                    "beams": [],
                    "objects": [],
                    "steps": 0,
                    "length": 0.0,
                    "compute": {"last": None, "median": None, "p99": None},
                    "closed": None,
                    "range_used": None,
                    "link": None,
                }
            )
        )
        page.goto(f"http://127.0.0.1:{port}/")
        page.wait_for_function("window.dppMonitor && dppMonitor.state.frame", timeout=30_000)
        seen = state(page, "S.messages")
        pos = page.evaluate("dppMonitor.cellCentre(3, 2)")
        page.mouse.click(pos["x"], pos["y"])
        page.keyboard.down("Shift")
        page.mouse.click(pos["x"], pos["y"])
        page.keyboard.up("Shift")
        page.click("#pause")
        while (msg := json.loads(feed.recv(timeout=30)))["type"] != "command":
            pass
        assert msg["command"] == {"type": "pause"}  # the first command the run gets
        wait(page, f"S.messages >= {seen + 1}")  # the reply to pause (after any to the clicks)
        assert state(page, "S.errors") == []


@pytest.mark.slow
def test_pages_closing_while_frames_flow_leave_the_demo_running_for_the_rest(start_monitor, browser):
    p, url, _ = start_monitor("--demo")
    pages = [browser.new_page() for _ in range(10)]
    for pg in pages:
        pg.goto(url)
    for pg in pages:
        pg.wait_for_function("window.dppMonitor && dppMonitor.state.frame", timeout=FIRST_FRAME_MS)
    for pg in pages[:8]:  # closed mid-run, one after another
        pg.close()
    try:
        for pg in pages[8:]:  # the rest see this run to its end, and the demo's next run begin
            seen = state(pg, "S.messages")
            wait(pg, f"S.messages > {seen + 50}")
            pg.wait_for_function(
                "document.getElementById('status').textContent === 'reached'", timeout=120_000
            )
            wait(pg, "S.frame !== null && S.frame.status === 'running'", 120_000)
    finally:
        for pg in pages[8:]:
            pg.close()
    p.terminate()
    assert p.wait(timeout=20) == 0
    err = p.stderr.read()
    assert err.count("a page left") >= 8 and "Traceback" not in err, err


def _big_map(path: Path, side: int) -> int:
    """A ``side`` x ``side`` Moving AI map, 20 % of its cells blocked at random, a free
    corner; returns how many cells are blocked."""
    rng = np.random.default_rng(1)
    blocked = rng.random((side, side)) < 0.2
    blocked[:64, :64] = False
    rows = np.where(blocked, ord("@"), ord(".")).astype(np.uint8)
    with path.open("wb") as f:
        f.write(f"type octile\nheight {side}\nwidth {side}\nmap\n".encode())
        for row in rows:
            f.write(row.tobytes() + b"\n")
    return int(blocked.sum())


@pytest.mark.slow
def test_a_4096_map_is_shown_live(start_monitor, page, tmp_path):
    big = tmp_path / "big.map"
    blocked = _big_map(big, 4096)
    _, url, port = start_monitor()
    page.goto(url)
    page.wait_for_function("document.getElementById('conn').textContent === 'connected'", timeout=30_000)
    nav = run_dpp(
        "navigate",
        str(big),
        "--start",
        "2,2",
        "--goal",
        "60,50",
        "--range",
        "5",
        "--json",
        "--monitor",
        str(port),
        timeout=900,
    )
    assert nav.returncode == 0 and "monitor" not in nav.stderr, nav.stderr  # the feed was never dropped
    result = json.loads(nav.stdout)
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=300_000)
    assert state(page, "[S.run.width, S.run.height]") == [4096, 4096]
    assert state(page, "S.truth.reduce((n, v) => n + v, 0)") == blocked  # the whole true map arrived
    assert state(page, "S.trail") == result["trajectory"]
    free_on_trail = state(page, "S.trail.every(([x, y]) => S.know[y * S.run.width + x] === 0)")
    assert free_on_trail and state(page, "S.know.some((v) => v === 1)")  # what the robot saw


def test_pause_is_shown_and_the_panel_fits_the_planner(demo):
    page = demo
    fresh_paused_run(page)
    page.wait_for_function("!document.getElementById('paused').hidden", timeout=30_000)  # the pause's echo
    assert state(page, "S.playing") is False
    page.click("#play")
    page.wait_for_function("document.getElementById('paused').hidden", timeout=30_000)
    assert "has no detective range" not in page.inner_text("#range")
    page.select_option("#planner", "dstar-lite")
    page.evaluate("window.__before = dppMonitor.state.run")
    page.click("#restart")
    wait(
        page,
        "S.run !== window.__before && S.run.planner === 'dstar-lite' && S.frame !== null",
        FIRST_FRAME_MS,
    )
    wait(page, "S.frame.index >= 1")
    assert "dstar-lite has no detective range" in page.inner_text("#range")
    assert "kept to the path" not in page.inner_text("#range")
    assert "R=" not in page.inner_text("#run-name")


def test_zoom_pan_and_the_cell_under_the_cursor(demo):
    page = demo
    fresh_paused_run(page)
    centre = page.evaluate("dppMonitor.cellCentre(10, 30)")
    page.mouse.move(centre["x"], centre["y"])
    assert page.inner_text("#cursor").startswith("cell (10, 30)")
    for _ in range(4):
        page.mouse.wheel(0, -100)  # zoom in about the cursor: the cell stays under it
    wait(page, "S.zoom > 2")
    page.mouse.move(centre["x"] + 1, centre["y"] + 1)
    assert page.inner_text("#cursor").startswith("cell (10, 30)")
    page.mouse.move(centre["x"], centre["y"])
    page.mouse.down()
    page.mouse.move(centre["x"] + 80, centre["y"], steps=5)  # a drag pans, and clicks no cell
    page.mouse.up()
    after = page.evaluate("dppMonitor.cellCentre(10, 30)")
    assert after["x"] == pytest.approx(centre["x"] + 80, abs=1)
    w = state(page, "S.run.width")
    before = state(page, f"S.truth[{30 * w + 10}]")
    page.mouse.click(after["x"], after["y"])  # a click on the zoomed map edits the cell under it
    wait(page, f"S.truth[{30 * w + 10}] === {1 - before}")
    page.click("#fit")
    assert state(page, "S.zoom") == 1


def _drive_frame(changed: list[list[int]], goal: list[int], **more) -> dict:
    """Frame 0 of a robot's run at (0, 0), every field as a feed sends it."""
    return {
        "type": "frame",
        "index": 0,
        "t": 0.0,
        "status": "running",
        "robot": [0, 0],
        "heading": 0.0,
        "goal": goal,
        "changed": changed,
        "truth": [],
        "old": None,
        "old_reset": False,
        "path": None,
        "window": None,
        "select": None,
        "waypoint": None,
        "evidence": None,
        "beams": [],
        "objects": [],
        "steps": 0,
        "length": 0.0,
        "compute": {"last": None, "median": None, "p99": None},
        "closed": None,
        "range_used": None,
        "link": None,
        **more,
    }


def _canvas_rgb(page, x: int, y: int) -> tuple[int, int, int]:
    """The canvas's colour at the centre of cell (x, y), read from its pixels."""
    return tuple(
        page.evaluate(
            f"""(() => {{
                const S = dppMonitor.state, k = S.cs * S.zoom, c = document.getElementById("map");
                const d = c.getContext("2d").getImageData(
                    Math.floor(S.ox + ({x} + 0.5) * k), Math.floor(S.oy + ({y} + 0.5) * k), 1, 1).data;
                return [d[0], d[1], d[2]];
            }})()"""
        )
    )


def test_the_host_s_evidence_is_drawn_in_greys_darker_where_more_likely_taken(start_monitor, page):
    """A robot's run with the host's evidence: within each of the three states a cell with
    stronger evidence of an obstacle is drawn darker, the states stay apart, the legend
    says so; a frame's changed levels repaint their cells."""
    from websockets.sync.client import connect

    from dplusplus.monitor.encode import evidence_tiles

    w, h = 8, 4
    log_odds = np.zeros((h, w), dtype=np.float32)
    cells = {  # (x, y): (state, log-odds)
        (1, 1): (1, 4.0),  # a wall the robot bumped
        (2, 1): (1, 0.5),  # a wall read once
        (1, 2): (0, -1.5),  # free, seen many times
        (2, 2): (0, -0.5),  # free, seen once
        (4, 1): (2, 0.3),  # unknown, leaning taken
        (4, 2): (2, -0.3),  # unknown, leaning free
        (6, 2): (0, -1.5),  # its level changes in the next frame
    }
    for (x, y), (_, lo) in cells.items():
        log_odds[y, x] = lo
    run = {
        "type": "run",
        "mode": "drive",
        "width": w,
        "height": h,
        "name": "greys",
        "truth": None,
        "start": [0, 0],
        "goal": [7, 0],
        "planner": "dstar_lite",
        "range": 0,
        "connectivity": 4,
        "speed": None,
        "controls": [],
    }
    frame = _drive_frame([[x, y, v] for (x, y), (v, _) in cells.items()], [7, 0], evidence=[])
    _, _, port = start_monitor()
    with connect(f"ws://127.0.0.1:{port}/feed") as feed:
        assert json.loads(feed.recv(timeout=30))["type"] == "pages"
        feed.send(json.dumps(run))
        for tile in evidence_tiles(log_odds):
            feed.send(json.dumps(tile))
        feed.send(json.dumps(frame))
        page.goto(f"http://127.0.0.1:{port}/")
        wait(page, "S.frame !== null && S.ev !== null", 30_000)
        wait(page, "S.dirty === null")  # drawn

        def grey(x: int, y: int) -> int:
            rgb = _canvas_rgb(page, x, y)
            assert max(rgb) - min(rgb) <= 2, rgb  # a grey, not a hue
            return rgb[0]

        strong_wall, weak_wall = grey(1, 1), grey(2, 1)
        sure_free, weak_free = grey(1, 2), grey(2, 2)
        unknown_taken, unknown_free = grey(4, 1), grey(4, 2)
        assert strong_wall < weak_wall < unknown_taken < unknown_free < weak_free < sure_free
        assert page.is_visible("#legend-evidence")
        assert "darker = more likely occupied" in page.inner_text("#legend-evidence")
        before = grey(6, 2)
        feed.send(json.dumps({**frame, "index": 1, "changed": [], "evidence": [[6, 2, -4]]}))
        wait(page, "S.frame.index === 1 && S.dirty === null")
        assert grey(6, 2) < before == sure_free
        assert state(page, "S.errors") == []


def test_a_run_without_evidence_is_drawn_in_the_three_states(start_monitor, page):
    """No evidence (a simulation without a host): the three states' colours and no grey legend."""
    from websockets.sync.client import connect

    _, _, port = start_monitor()
    with connect(f"ws://127.0.0.1:{port}/feed") as feed:
        assert json.loads(feed.recv(timeout=30))["type"] == "pages"
        run = {"type": "run", "mode": "drive", "width": 6, "height": 3, "truth": None}
        feed.send(json.dumps({**run, "start": [0, 0], "goal": [5, 0], "planner": "dpp", "controls": []}))
        changed = [[1, 1, 1], [2, 1, 0], [3, 1, 2]]
        feed.send(json.dumps(_drive_frame(changed, [5, 0])))
        page.goto(f"http://127.0.0.1:{port}/")
        wait(page, "S.frame !== null && S.dirty === null", 30_000)
        assert state(page, "S.ev") is None and not page.is_visible("#legend-evidence")
        assert _canvas_rgb(page, 1, 1) == (43, 43, 43)  # COLOURS.blocked
        assert _canvas_rgb(page, 2, 1) == (255, 255, 255)  # COLOURS.free
        assert _canvas_rgb(page, 3, 1) == (201, 201, 201)  # COLOURS.unknownFree
        assert state(page, "S.errors") == []


def _canvas_rgb_at(page, x: float, y: float, dx: str = "0") -> tuple[int, int, int]:
    """The canvas's colour at point (x, y) in cells, ``dx`` (a JavaScript expression of ``r``
    and ``lw``, the robot's radius and outline width in pixels) pixels to the right."""
    return tuple(
        page.evaluate(
            f"""(() => {{
                const S = dppMonitor.state, k = S.cs * S.zoom, c = document.getElementById("map");
                const r = Math.max(3, k * 0.42), lw = Math.max(1.5, r * 0.22);
                const d = c.getContext("2d").getImageData(
                    Math.floor(S.ox + {x} * k + ({dx})), Math.floor(S.oy + {y} * k), 1, 1).data;
                return [d[0], d[1], d[2]];
            }})()"""
        )
    )


def test_the_estimated_pose_is_an_outline_beside_the_filled_true_robot(start_monitor, page):
    """A body that knows both poses: the robot filled at its true pose, its estimate a ring
    where the estimate is (hollow), a legend line; a frame without them: the robot at its
    cell, no ring, no legend line."""
    from websockets.sync.client import connect

    def red(rgb) -> bool:
        return all(abs(a - b) <= 12 for a, b in zip(rgb, ROBOT_RGB))

    true, est = [2.5, 2.5, 0.0], [5.3, 1.6, 90.0]
    run = {"type": "run", "mode": "navigate", "width": 8, "height": 4, "truth": None, "controls": []}
    _, _, port = start_monitor()
    with connect(f"ws://127.0.0.1:{port}/feed") as feed:
        assert json.loads(feed.recv(timeout=30))["type"] == "pages"
        feed.send(json.dumps({**run, "start": [2, 2], "goal": [7, 0], "planner": "dpp"}))
        frame = _drive_frame([], [7, 0], robot=[2, 2], true_pose=true, estimate=est)
        feed.send(json.dumps(frame))
        page.goto(f"http://127.0.0.1:{port}/")
        wait(page, "S.frame !== null && S.frame.estimate !== null && S.dirty === null", 30_000)
        page.evaluate("new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)))")
        assert red(_canvas_rgb_at(page, 2.5, 2.5))  # the true robot, filled
        assert red(_canvas_rgb_at(page, 5.3, 1.6, "-(r - lw / 2)"))  # the ring, left of the estimate
        assert red(_canvas_rgb_at(page, 5.3, 1.6, "r - lw / 2"))  # and right of it
        assert not red(_canvas_rgb_at(page, 5.3, 1.6))  # hollow: an outline, not a robot
        assert not red(_canvas_rgb_at(page, 4.0, 2.0))  # nothing between the two
        assert page.is_visible("#legend-estimate")
        assert "estimate of its pose" in page.inner_text("#legend-estimate")
        feed.send(json.dumps({**_drive_frame([], [7, 0], robot=[2, 2]), "index": 1}))
        wait(page, "S.frame.index === 1 && S.dirty === null")
        page.evaluate("new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)))")
        assert red(_canvas_rgb_at(page, 2.5, 2.5))
        assert not red(_canvas_rgb_at(page, 5.3, 1.6, "-(r - lw / 2)"))  # no ring any more
        assert not page.is_visible("#legend-estimate")
        assert state(page, "S.errors") == []


@pytest.mark.physics
def test_a_physics_run_s_recording_replays_its_evidence_and_its_estimate(start_monitor, page, tmp_path):
    """``navigate --robot physics --record``, then ``dpp monitor RUN.mcap``: the page draws the
    host's evidence in greys and the estimate beside the true robot, legend lines and all."""
    needs_extra("record", "mcap", "rosbags")
    needs_extra("physics", "mujoco")
    run = tmp_path / "physics.mcap"
    nav = run_dpp(
        "navigate", "--scenario", "paper-robot-maze", "--robot", "physics", "--record", str(run), timeout=600
    )
    assert nav.returncode == 0, nav.stderr
    _, url, _ = start_monitor(str(run))
    page.goto(url)
    page.wait_for_function("window.dppMonitor && dppMonitor.state.frame", timeout=FIRST_FRAME_MS)
    page.evaluate("""() => { const s = document.getElementById('seek');
                             s.value = s.max; s.dispatchEvent(new Event('input')); }""")
    page.wait_for_function("document.getElementById('status').textContent === 'reached'", timeout=60_000)
    wait(page, "S.dirty === null")
    assert state(
        page, "S.ev !== null && S.ev.some((v) => v - 15 >= 4)"
    )  # walls the host saw (byte: level + 15)
    assert page.is_visible("#legend-evidence") and page.is_visible("#legend-estimate")
    true, est = state(page, "S.frame.true_pose"), state(page, "S.frame.estimate")
    assert est != true and abs(est[0] - true[0]) < 0.5 and abs(est[1] - true[1]) < 0.5
    assert [int(v // 1) for v in true[:2]] == state(page, "S.frame.robot")
    assert state(page, "S.errors") == []
