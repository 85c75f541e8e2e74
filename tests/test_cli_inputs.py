"""Bad and extreme input to ``dpp``, as a new user types it: one line, the right exit code.

Each case runs the real program (``python -m dplusplus.cli``) with a timeout, so
a hang or a memory blow-up fails the test instead of stalling the suite.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest

from dplusplus.cli import main
from dplusplus.sensing.extent import map_diagonal
from helpers import needs_extra
from helpers import run_dpp as dpp

TIMING_FIELDS = ("first_move_s", "cycle_s", "sim_time_s")


def one_line_error(p: subprocess.CompletedProcess, code: int, needle: str) -> None:
    assert p.returncode == code, p.stderr
    assert p.stderr.count("\n") == 1, p.stderr
    assert needle in p.stderr
    assert "Traceback" not in p.stderr and "Warning" not in p.stderr


@pytest.fixture
def open_map(tmp_path) -> str:
    p = tmp_path / "open.txt"
    p.write_text(("." * 30 + "\n") * 30)
    return str(p)


@pytest.fixture
def wall_map(tmp_path) -> str:
    rows = ["." * 12] * 9
    rows[4] = "..########.."
    p = tmp_path / "wall.txt"
    p.write_text("\n".join(rows) + "\n")
    return str(p)


# -- moving objects and the clock ---------------------------------------------
@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--dyn-speed", "1e12"], "steps during one 0.02 s robot action"),
        (["--cycle-ms", "1e9"], "--cycle-ms: must be at most 3600000 ms"),
        (["--cycle-ms", "1e300"], "--cycle-ms: must be at most"),
        (["--cycle-ms", "3600000"], "steps during one 3600 s robot action"),
        (["--dyn-speed", "200", "--robot", "diffdrive"], "steps during one 0.6 s robot action"),
    ],
)
def test_objects_too_fast_for_the_clock_are_refused(open_map, extra, needle):
    p = dpp("navigate", open_map, "--start", "0,0", "--goal", "29,29", "--dynamic", "3", *extra)
    one_line_error(p, 2, needle)


def test_a_huge_cycle_without_objects_is_refused_too(open_map):
    p = dpp("navigate", open_map, "--start", "0,0", "--goal", "29,29", "--cycle-ms", "1e300")
    one_line_error(p, 2, "--cycle-ms")


# -- size-like options: clipped to the map, same run as the map's diagonal ----------
def _run_json(*argv: str) -> tuple[int, dict]:
    p = dpp("navigate", *argv, "--json")
    assert "Traceback" not in p.stderr, p.stderr
    j = json.loads(p.stdout)
    for key in TIMING_FIELDS:
        j.pop(key)
    return p.returncode, j


@pytest.mark.parametrize(
    ("option", "huge", "extra"),
    [
        ("--range", str(10**30), []),
        ("--sensor-range", str(10**9), ["--sensor", "los"]),
        ("--clearance", "1e9", []),
        ("--lookahead", str(10**9), ["--algo", "lss-lrta"]),
    ],
)
def test_size_like_options_are_clipped_to_the_map(wall_map, option, huge, extra):
    # 12 x 9 map: distances are clipped to its diagonal, the lookahead to its 108 cells.
    clipped = str(12 * 9) if option == "--lookahead" else str(map_diagonal(12, 9))
    base = [wall_map, "--start", "1,8", "--goal", "10,0", *extra]
    code, huge_run = _run_json(*base, option, huge)
    code_clipped, clipped_run = _run_json(*base, option, clipped)
    assert code == code_clipped and huge_run == clipped_run
    assert huge_run["trajectory"][0] == [1, 8]


# -- cells ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "{m}", "--start", "-1,0", "--goal", "3,3"], "start (-1, 0) is outside the 30x30 map"),
        (["plan", "{m}", "--start", "0,0", "--goal", "-2,-7"], "goal (-2, -7) is outside"),
        (["navigate", "{m}", "--start", "-1,0", "--goal", "3,3"], "start (-1, 0) is outside"),
        (["navigate", "{m}", "--goal", "3,-1", "--start", "0,0"], "goal (3, -1) is outside"),
        (["plan", "{m}", "--start=-1,0", "--goal", "3,3"], "start (-1, 0) is outside"),
        (["plan", "{m}", "--start", "-1", "--goal", "3,3"], "X,Y"),
    ],
)
def test_negative_cells_reach_the_cell_check(open_map, argv, needle):
    one_line_error(dpp(*[a.replace("{m}", open_map) for a in argv]), 2, needle)


# -- help -----------------------------------------------------------------------------
@pytest.mark.parametrize("command", ["plan", "scen", "navigate"])
def test_help_names_the_map_formats_and_the_exit_codes(command):
    from dplusplus.world.io import LOAD_EXTENSIONS

    p = dpp(command, "--help")
    assert p.returncode == 0
    text = " ".join(p.stdout.split())
    assert all(ext in text for ext in LOAD_EXTENSIONS)
    assert "exit codes:" in text and "2 bad input" in text and "70 internal error" in text
    assert "3 unreachable" in text and "4 step limit" in text and "5 stuck" in text
    if command == "navigate":
        from dplusplus.world.objects import MAX_STEPS_PER_ACTION

        assert "clipped" in text and "diagonal" in text
        assert f"more than {MAX_STEPS_PER_ACTION} steps per robot action" in text


# -- a .scen whose map is elsewhere ---------------------------------------------------
def test_scen_without_its_map_says_where_it_looked(tmp_path, movingai):
    scen = tmp_path / "arena.map.scen"
    scen.write_bytes((movingai / "dao" / "arena.map.scen").read_bytes())
    p = dpp("scen", str(scen))
    one_line_error(p, 2, str(tmp_path / "arena.map"))
    # ... and with --map it runs
    p = dpp("scen", str(scen), "--map", str(movingai / "dao" / "arena.map"), "--limit", "3")
    assert p.returncode == 0 and "3 of 160 problems" in p.stdout


# -- internal errors ------------------------------------------------------------------
def test_a_value_error_inside_a_planner_is_an_internal_error(monkeypatch, capsys, open_map):
    from dplusplus.planners.dpp import DPlusPlus

    def broken(self, knowledge, robot, changed=None):
        raise ValueError("a bug, not the user's input")

    monkeypatch.setattr(DPlusPlus, "decide", broken)
    monkeypatch.delenv("DPP_DEBUG", raising=False)
    code = main(["navigate", open_map, "--start", "0,0", "--goal", "29,29"])
    err = capsys.readouterr().err
    assert code == 70
    assert err == "dpp: internal error (ValueError): a bug, not the user's input\n"


def test_bad_input_raised_deep_inside_is_still_exit_2(capsys, open_map):
    # Raised by the object placement, not by the parser: still the user's to fix.
    code = main(["navigate", open_map, "--start", "0,0", "--goal", "29,29", "--dynamic", "2000"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("dpp: error: cannot place 2000 objects")


# -- progress ----------------------------------------------------------------------------
class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def no_delay(monkeypatch):
    import importlib

    loop = importlib.import_module("dplusplus.navigation.loop")  # where the bar is made
    monkeypatch.setattr(loop, "PROGRESS_DELAY_S", 0.0)


def test_navigate_shows_progress_only_on_a_terminal(monkeypatch, no_delay):
    from dplusplus import DPlusPlus, Grid, navigate

    for stream, shown in ((_Terminal(), True), (io.StringIO(), False)):
        monkeypatch.setattr(sys, "stderr", stream)
        r = navigate(Grid.empty(30, 30), (0, 0), (29, 29), DPlusPlus(3))
        assert r.status == "reached"
        assert ("navigate:" in stream.getvalue() and "step" in stream.getvalue()) == shown
    stream = io.StringIO()  # forced on, whatever the stream
    monkeypatch.setattr(sys, "stderr", stream)
    navigate(Grid.empty(30, 30), (0, 0), (29, 29), DPlusPlus(3), progress=True)
    assert "navigate:" in stream.getvalue()
    stream = _Terminal()  # forced off
    monkeypatch.setattr(sys, "stderr", stream)
    navigate(Grid.empty(30, 30), (0, 0), (29, 29), DPlusPlus(3), progress=False)
    assert stream.getvalue() == ""


def test_cli_progress_not_with_json_to_a_program(monkeypatch, capsys, no_delay, open_map):
    args = ["navigate", open_map, "--start", "0,0", "--goal", "29,29"]
    for extra, shown in (([], True), (["--json"], False)):
        stream = _Terminal()
        monkeypatch.setattr(sys, "stderr", stream)  # stdout stays captured: not a terminal
        assert main(args + extra) == 0
        assert ("navigate:" in stream.getvalue()) == shown
    capsys.readouterr()


# -- bad input of every kind: one line, exit 2, nothing on stdout ------------------------
def refused(p: subprocess.CompletedProcess, *needles: str) -> None:
    """Exit 2, one line on stderr naming ``needles``, nothing on stdout, no traceback."""
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert p.stdout == "", p.stdout[:500]
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("dpp: error: "), p.stderr[-2000:]
    assert "Traceback" not in p.stderr
    for needle in needles:
        assert needle in p.stderr, (needle, p.stderr)


DEEP = 5000


@pytest.fixture
def deep_yaml(tmp_path) -> str:
    """A map YAML whose image key holds a list nested 5,000 deep (about 10 KB)."""
    p = tmp_path / "deep.yaml"
    p.write_text("image: " + "[" * DEEP + "]" * DEEP + "\n", encoding="utf-8")
    return str(p)


def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # nothing listens there once closed


DRIVE = ["drive", "--size", "7x6", "--start", "0,0", "--heading", "E", "--goal", "6,5"]
SIM = ["robot-sim", "{m}", "--start", "0,0", "--heading", "E"]


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["plan", "{deep}", "--start", "0,0", "--goal", "1,1"], ["nested more than"]),
        (
            ["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--knowledge-in", "{deep}"],
            ["nested more than"],
        ),
        ([*DRIVE, "--port", "socket://127.0.0.1:9", "--baud", str(10**30)], ["--baud", "12,000,000"]),
        ([*SIM, "--pty", "--baud", str(10**30)], ["--baud", "12,000,000"]),
        ([*DRIVE, "--port", "socket://127.0.0.1:9", "--baud", "1_0"], ["--baud", "integer"]),
        (
            [
                "drive",
                "--port",
                "socket://127.0.0.1:9",
                "--size",
                "100000x100000",
                "--start",
                "0,0",
                "--heading",
                "E",
                "--goal",
                "6,5",
            ],
            ["--size", "67,108,864 cells"],
        ),
        ([*DRIVE, "--port", "socket://127.0.0.1:99999"], ["1 to 65535", "99999"]),
        ([*DRIVE, "--port", "socket://127.0.0.1"], ["socket://HOST:PORT"]),
        ([*DRIVE, "--port", "socket://:5000"], ["socket://HOST:PORT"]),
        ([*DRIVE, "--port", "rfc2217://127.0.0.1:1_0"], ["1 to 65535"]),
        (["plan", "{m}", "--start", "1_0,2", "--goal", "1,1"], ["--start", "'1_0,2'"]),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,\u0662"], ["--goal"]),
        ([*SIM, "--listen", "127.0.0.1:1_0"], ["--listen"]),
        (
            [
                "drive",
                "--port",
                "socket://127.0.0.1:9",
                "--size",
                "7x6",
                "--start",
                "0,0",
                "--heading",
                "E",
                "--goal",
                "6,5",
                "--max-steps",
                "1_000",
            ],
            ["--max-steps"],
        ),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--cycle-ms", "2_0"], ["--cycle-ms"]),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--connectivity", "0_8"], ["--connectivity"]),
        ([*SIM, "--pty", "--faults", "drop=0_1"], ["--faults"]),
        (
            ["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--monitor", "http://127.0.0.1:99999/"],
            ["--monitor"],
        ),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--monitor", "127.0.0.1:1_0"], ["--monitor"]),
        ([*SIM, "--pty", "--ranger-noise", "sharp:scale=1_0"], ["scale"]),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--give-way", "-1"], ["--give-way", ">= 0"]),
        (["navigate", "{m}", "--start", "0,0", "--goal", "1,1", "--give-way", "x"], ["--give-way", "'x'"]),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, open_map, deep_yaml, argv, needles):
    fill = {"{m}": open_map, "{deep}": deep_yaml, "{out}": str(tmp_path / "out")}
    refused(dpp(*[fill.get(a, a) for a in argv]), *needles)
    assert not (tmp_path / "out").exists()  # refused before any suite ran


@pytest.mark.parametrize(
    ("address", "needle"),
    [
        ("garbage", "tcp://HOST:PORT"),
        ("tcp://127.0.0.1", "tcp://HOST:PORT"),
        ("tcp://127.0.0.1:99999", "65535"),
    ],
)
def test_a_bad_scheduler_address_is_one_line_and_exit_2(tmp_path, address, needle):
    needs_extra("bench", "distributed")  # without it, the missing extra is named first
    refused(dpp("bench", "cycle", "--quick", "--scheduler", address, "--out", str(tmp_path / "out")), needle)
    assert not (tmp_path / "out").exists()  # refused before any suite ran


def test_an_unreachable_scheduler_is_refused_within_seconds(tmp_path):
    import time

    needs_extra("bench", "distributed")

    from dplusplus.bench.sweep import SCHEDULER_CONNECT_S

    address = f"tcp://127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    p = dpp("bench", "cycle", "--quick", "--scheduler", address, "--out", str(tmp_path / "out"))
    elapsed = time.monotonic() - t0
    refused(p, "--scheduler", "cannot reach", address)
    assert elapsed < SCHEDULER_CONNECT_S + 10  # the interpreter's start, and the one try
    assert not (tmp_path / "out").exists()


def test_the_scheduler_without_the_bench_extra_names_it(tmp_path):
    import os

    from helpers import subprocess_env

    site = tmp_path / "_blocked"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        "import sys\nsys.modules['distributed'] = None\n", encoding="utf-8"
    )
    env = subprocess_env()
    env["PYTHONPATH"] = os.pathsep.join([str(site), env["PYTHONPATH"]])
    argv = ["bench", "cycle", "--quick", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "out")]
    p = subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    refused(p, "bench --scheduler", "the bench extra", "distributed")
    assert not (tmp_path / "out").exists()
