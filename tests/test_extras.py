"""A command or option that needs a missing extra: one line naming it, exit 2, nothing run.

Each case runs the real command line in a child process whose ``sitecustomize``
makes the extra's packages unimportable (``sys.modules[name] = None``), so the
cases hold whatever this environment has installed.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from dplusplus.extras import EXTRAS, MissingExtraError, explain, load, require
from dplusplus.world.io import data_path
from helpers import subprocess_env

MAZE = str(data_path("fig20_maze.txt"))
TIMEOUT_S = 120
NAV = ["navigate", MAZE, "--start", "0,0", "--goal", "6,5"]
DRIVE = [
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
    "--link-timeout",
    "1",
]
SIM = ["robot-sim", MAZE, "--start", "0,0", "--heading", "E", "--pty"]


def run_without(blocked: tuple[str, ...], *argv: str, cwd: Path) -> subprocess.CompletedProcess:
    """``dpp ARGV`` in a child in which ``blocked`` (packages) cannot be imported."""
    site = cwd / "_blocked"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(
        "import sys\n" + "".join(f"sys.modules[{m!r}] = None\n" for m in blocked), encoding="utf-8"
    )
    env = subprocess_env()
    env["PYTHONPATH"] = os.pathsep.join([str(site), env["PYTHONPATH"]])
    return subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", *argv],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env=env,
        cwd=cwd,
        check=False,
    )


def one_line(p: subprocess.CompletedProcess) -> str:
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


def assert_refused(p: subprocess.CompletedProcess, extra: str, *words: str) -> None:
    """Exit 2, nothing on stdout, one line on stderr naming the extra and how to install it."""
    line = one_line(p)
    assert p.returncode == 2 and p.stdout == "", (p.returncode, p.stdout, p.stderr)
    assert line.startswith("dpp: error: ") and line.count("dpp: error:") == 1, line
    assert f"needs the {extra} extra" in line and f"pip install -e '.[{extra}]'" in line, line
    for word in words:
        assert word in line, line


# (what, the extra it needs, packages made unimportable, argv, what must not appear)
CASES = [
    (
        "navigate --robot physics",
        "physics",
        ("mujoco",),
        [*NAV, "--robot", "physics", "--knowledge-out", "k.yaml"],
        ["k.yaml", "k.pgm"],
    ),
    (
        "navigate --robot physics --animation",
        "physics",
        ("imageio",),
        [*NAV, "--robot", "physics", "--animation", "run.gif"],
        ["run.gif"],
    ),
    (
        "navigate --robot physics --animation",
        "physics",
        ("imageio_ffmpeg",),
        [*NAV, "--robot", "physics", "--animation", "run.mp4"],
        ["run.mp4"],
    ),
    ("navigate --record", "record", ("mcap",), [*NAV, "--record", "run.mcap"], ["run.mcap"]),
    ("navigate --record", "record", ("rosbags",), [*NAV, "--record", "run.mcap"], ["run.mcap"]),
    ("navigate --monitor", "monitor", ("websockets",), [*NAV, "--monitor", "127.0.0.1:9"], []),
    ("drive --record", "record", ("mcap",), [*DRIVE, "--record", "run.mcap"], ["run.mcap"]),
    ("drive --monitor", "monitor", ("websockets",), [*DRIVE, "--monitor", "127.0.0.1:9"], []),
    ("monitor", "monitor", ("uvicorn",), ["monitor", "--port", "0"], []),
    ("robot-sim --body physics", "physics", ("mujoco",), [*SIM, "--body", "physics"], []),
    (
        "robot-sim --body physics",
        "physics",
        ("mujoco",),
        [*SIM, "--body", "physics", "--firmware", "no-such.elf"],
        [],
    ),
    (
        "robot-sim --scene-png",
        "physics",
        ("imageio",),
        [*SIM, "--body", "physics", "--scene-png", "end.png"],
        ["end.png"],
    ),
    ("ros2", "ros2", ("cyclonedds",), ["ros2", "--loopback", "--duration", "1"], []),
    ("ros2", "ros2", ("rosbags",), ["ros2", "--loopback", "--duration", "1"], []),
    (
        "robot-sim --ros2",
        "ros2",
        ("cyclonedds",),
        ["robot-sim", MAZE, "--start", "0,0", "--heading", "E", "--ros2", "--loopback", "--duration", "1"],
        [],
    ),
    ("bench known", "bench", ("pyastar2d",), ["bench", "known", "--quick", "--out", "out"], ["out"]),
    ("bench physics", "physics", ("mujoco",), ["bench", "physics", "--out", "out"], ["out"]),
    (
        "bench --scheduler",
        "bench",
        ("dask", "distributed"),
        ["bench", "cycle", "--quick", "--scheduler", "tcp://127.0.0.1:9", "--out", "out"],
        ["out"],
    ),
]


@pytest.mark.parametrize(
    ("what", "extra", "blocked", "argv", "files"), CASES, ids=[f"{c[0]} without {c[2][0]}" for c in CASES]
)
def test_a_missing_extra_is_one_line_and_nothing_runs(tmp_path, what, extra, blocked, argv, files):
    p = run_without(blocked, *argv, cwd=tmp_path)
    assert_refused(p, extra, what.split(" --")[0])
    left = sorted(x.name for x in tmp_path.iterdir() if x.name != "_blocked")
    assert left == [], left
    assert not any((tmp_path / f).exists() for f in files)


def test_the_monitor_replay_needs_the_record_extra(tmp_path):
    p = run_without(("mcap",), "monitor", "run.mcap", "--port", "0", cwd=tmp_path)
    # the monitor's own packages are checked first: without them it is that extra
    assert_refused(p, "record" if all(_installed(m) for m in EXTRAS["monitor"]) else "monitor")


def test_paper_runs_without_the_physics_extra_and_says_what_it_left_out(tmp_path):
    p = run_without(("mujoco",), "paper", "--quick", "--only", "physical", "--out", "rep", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    notes = [x for x in p.stderr.splitlines() if not x.startswith("dpp: compiling")]
    assert len(notes) == 1 and "Traceback" not in p.stderr, p.stderr
    assert notes[0].startswith("dpp: paper: the grid rows only: the physical robot")
    assert "needs the physics extra" in notes[0]
    report = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert "**Physical robot.** Not run" in report and "pip install -e '.[physics]'" in report


def _installed(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


# -- the Python API ------------------------------------------------------------------
def test_require_raises_an_import_error_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "uvicorn", None)
    with pytest.raises(MissingExtraError) as info:
        require("monitor", "the monitor", "uvicorn")
    e = info.value
    assert isinstance(e, ImportError) and e.name == "uvicorn" and e.extra == "monitor"
    assert e.missing == ("uvicorn",)
    assert str(e) == (
        "the monitor needs the monitor extra (uvicorn is not installed; "
        "pip install -e '.[monitor]' in a clone)"
    )
    # all of the extra's packages by default, each one missing named, the first as ``name``
    for module in EXTRAS["monitor"]:
        monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(MissingExtraError) as info:
        require("monitor", "the monitor")
    assert info.value.name == "starlette" and info.value.missing == EXTRAS["monitor"]
    assert str(info.value) == (
        "the monitor needs the monitor extra (starlette, uvicorn, websockets "
        "are not installed; pip install -e '.[monitor]' in a clone)"
    )
    with pytest.raises(ImportError):
        load("monitor", "the monitor", "uvicorn")
    with pytest.raises(KeyError):
        require("no-such-extra", "x")


@pytest.fixture
def no_mujoco(monkeypatch):
    """``import mujoco`` fails, and dplusplus.physics is imported afresh."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    for name in [m for m in sys.modules if m.startswith("dplusplus.physics")]:
        monkeypatch.delitem(sys.modules, name)


def test_the_physics_body_without_mujoco(no_mujoco):
    from dplusplus.planners.registry import make_planner
    from dplusplus.system.embodied import require_body, run_embodied
    from dplusplus.world.io import load_map

    with pytest.raises(MissingExtraError, match="the physics body needs the physics extra"):
        require_body("physics")
    planner = make_planner("dpp", detective_range=3, connectivity=4)
    with pytest.raises(MissingExtraError):
        run_embodied(load_map(MAZE), (0, 0), (6, 5), planner, body="physics")
    with pytest.raises(MissingExtraError):
        import dplusplus.physics  # noqa: F401
    from dplusplus.system.sim import RobotSim

    with pytest.raises(MissingExtraError):
        RobotSim(load_map(MAZE), (0, 0), "E", body="physics")


def test_a_recording_without_the_record_extra(monkeypatch, tmp_path):
    from dplusplus.ros import Recorder, read_frames

    monkeypatch.setitem(sys.modules, "mcap", None)
    for name in [m for m in sys.modules if m.startswith("mcap.")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(MissingExtraError, match="a recording needs the record extra"):
        Recorder(tmp_path / "run.mcap")
    assert not (tmp_path / "run.mcap").exists()
    with pytest.raises(MissingExtraError):
        list(read_frames(tmp_path / "run.mcap"))


def test_the_monitor_without_its_extra(monkeypatch):
    from dplusplus.monitor import serve

    monkeypatch.setitem(sys.modules, "starlette", None)
    with pytest.raises(MissingExtraError, match="the monitor needs the monitor extra"):
        serve(port=0)
    # its modules too, imported without it
    monkeypatch.setitem(sys.modules, "websockets", None)
    for name in [
        m
        for m in sys.modules
        if m.startswith(("starlette.", "websockets."))
        or m in ("dplusplus.monitor.server", "dplusplus.monitor.feed")
    ]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(MissingExtraError, match="the monitor needs the monitor extra"):
        import dplusplus.monitor.server
    with pytest.raises(MissingExtraError, match="the monitor's feed needs the monitor extra"):
        import dplusplus.monitor.feed  # noqa: F401


def test_an_unchecked_import_is_still_named():
    assert explain(ModuleNotFoundError("x", name="scipy.sparse"), "bench") == (
        "bench needs the bench extra (scipy is not installed; pip install -e '.[bench]' in a clone)"
    )
    assert "cobs, a dependency of dplusplus" in str(explain(ModuleNotFoundError("x", name="cobs"), "drive"))
    assert explain(ModuleNotFoundError("x", name="no_such_thing"), "drive") is None
