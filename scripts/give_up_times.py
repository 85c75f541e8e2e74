"""How long ``dpp drive`` takes to give up on a dead line, by kind of line and transport.

Each run starts ``dpp robot-sim`` on the Fig. 20 maze (on a pty or a TCP socket) with
one dead-line fault from 1.5 s after the host's first byte (``cut``: the robot hears
nothing but its REPORTs still arrive; ``echo``: the line loops the host's bytes back;
``flood``: 20,000 garbage bytes a second on the robot's input), plus ``--port loop://``
with no robot at all, and prints the ``link`` figures of ``dpp drive --json``:
``gave_up_after_s`` (from the robot's last answer to the host giving up) and the
host's whole wall time.

Usage: ``python scripts/give_up_times.py [--link-timeout S] [--runs N]``
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MAZE = str(REPO / "src" / "dplusplus" / "world" / "data" / "fig20_maze.txt")
DEAD = {"cut": "cut=1.5", "echo": "echo=1.5", "flood": "flood=20000@1.5"}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def drive(port: str, link_timeout: float) -> dict[str, float]:
    argv = [sys.executable, "-m", "dplusplus.cli", "drive", "--port", port, "--size", "7x6"]
    argv += ["--start", "0,0", "--heading", "E", "--goal", "6,5", "--range", "3", "--json"]
    argv += ["--link-timeout", str(link_timeout)]
    t0 = time.monotonic()
    d = subprocess.run(argv, capture_output=True, text=True, env=_env(), timeout=300, check=False)
    wall = time.monotonic() - t0
    if d.returncode != 6:
        raise SystemExit(f"expected exit 6, got {d.returncode}: {d.stderr.strip()}")
    link = json.loads(d.stdout)["link"]
    return {"gave_up_after_s": link["gave_up_after_s"], "process_s": wall}


def one(kind: str, where: str, link_timeout: float) -> dict[str, float]:
    if kind == "loop":
        return drive("loop://", link_timeout)
    flag = "--pty" if where == "pty" else "--listen=127.0.0.1:0"
    argv = [sys.executable, "-m", "dplusplus.cli", "robot-sim", MAZE, "--start", "0,0", "--heading", "E"]
    argv += [flag, "--watchdog", "0.5", "--faults", DEAD[kind]]
    robot = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=_env())
    try:
        assert robot.stdout is not None
        port = robot.stdout.readline().strip()
        return drive(port, link_timeout)
    finally:
        robot.send_signal(signal.SIGTERM)
        robot.communicate(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--link-timeout", type=float, default=3.0)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    cases = [(k, w) for k in DEAD for w in ("pty", "tcp")] + [("loop", "loop://")]
    print("| line | transport | gave_up_after_s median (max) | dpp drive process s median |")
    print("| --- | --- | --- | --- |")
    for kind, where in cases:
        runs = [one(kind, where, a.link_timeout) for _ in range(a.runs)]
        g = [r["gave_up_after_s"] for r in runs]
        p = [r["process_s"] for r in runs]
        print(
            f"| {kind} | {where} | {statistics.median(g):.3f} ({max(g):.3f}) | {statistics.median(p):.1f} |"
        )


if __name__ == "__main__":
    main()
