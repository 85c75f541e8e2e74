"""Check that two source trees give the same ``dpp`` outputs, timings apart.

Runs a fixed list of ``dpp navigate --json``, ``dpp drive --json`` (against
``dpp robot-sim MAP --pty``, grid body) and ``dpp demo`` runs with each tree,
drops the wall-clock figures (``first_move_s``, ``cycle_s``, ``plan_time_s``,
the link's ``wall_s`` and ``outage_s``, a robot's ``age_s``: every ``*_s`` field
but ``sim_time_s``; the demo table's "1st move" and "med cycle" columns) and
compares the rest: the JSON, the exit code, stderr (the numba compile notice
apart) and, for the demo, the table and the pictures' bytes.  ``sim_time_s`` is
simulated, so it is compared, and named when it differs; in ``drive`` it is the
link's real time, so there it is noise.

Fields that vary from one run to the next of the same tree (found by running
this script with the same tree as ``--old`` and ``--new``, several times) are
listed per run as noise: they are shown when they differ but do not count as a
difference.  So far: ``sim_time_s`` in both drive runs and in every point-robot
run (a point robot's cycle lasts max(20 ms, the planner's compute), so a cycle
slowed past 20 ms on a busy machine shows there), and with ``--faults``
both ends' link counters (frames sent and received, retransmissions, CRC errors,
duplicates, healed acks, garbage bytes), which hang on the retransmission timer.

Prints SAME or DIFF per run with the differing fields, and exits 0 if and only
if every run is the same.  Runs one command at a time, under ``nice``.

Usage, from the repository root::

    python scripts/same_outputs.py --old /tmp/old-tree/src --new /tmp/new-tree/src

Options: ``--only SUBSTRING`` (runs whose name contains it), ``--list``,
``--python`` (default: this interpreter), ``--cache-old DIR`` / ``--cache-new
DIR`` (``XDG_CACHE_HOME`` for each tree, so the numba caches stay apart).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

DATA = Path("dplusplus", "world", "data")  # the built-in maps, under a src folder (the new one's are used)
PLANNERS = ("dpp", "dppm", "astar", "dijkstra", "astar-replan", "dstar", "dstar-focused", "dstar-lite")
PLANNERS += ("apf", "greedy", "lrta", "lss-lrta", "rtaa")  # as dpp navigate --help lists them
MAPS = {  # file: (start, goal, detective range), as dpp demo (fig20_maze: its README's)
    "u_trap.txt": ("24,24", "24,3", "5"),
    "fig20_maze.txt": ("0,0", "6,5", "3"),
    "maze-32-32-2.map": ("1,1", "30,31", "3"),
    "open_field.txt": ("1,46", "62,1", "10"),
}
SIMULATED = {"sim_time_s"}
# Seen to vary between two runs of the same tree (drive runs against a real-time robot-sim): paths
# below "json." (an entry ending in "." names every field under it).  With faults on the line, how many
# frames go out, are retransmitted, damaged or duplicated hangs on the retransmission timer, so both
# ends' link counters vary; the commands, the path and the poses do not.
DRIVE_NOISE = ("sim_time_s",)
FAULTY_DRIVE_NOISE = (*DRIVE_NOISE, "link.", "sim.json.link.")
TIMEOUT_S = 600


@dataclass(frozen=True)
class Run:
    name: str
    kind: str  # navigate, drive or demo
    args: tuple[str, ...] = ()
    sim_args: tuple[str, ...] = ()  # drive: robot-sim's arguments
    noise: tuple[str, ...] = ()


def _navigate(data: Path, file: str, *extra: str, algo: str = "dpp") -> Run:
    name = " ".join(["navigate", file, *(extra or ("--algo", algo))])
    start, goal, rng = MAPS[file]
    args = (str(data / file), "--start", start, "--goal", goal, "--range", rng, "--algo", algo, *extra)
    # a point robot's simulated time holds the compute times that pass the cycle time
    noise = () if "--robot" in extra else ("sim_time_s",)
    return Run(name, "navigate", args, noise=noise)


def runs(data: Path) -> list[Run]:
    """The fixed list of runs, on the maps in ``data``."""
    out = []
    for file in MAPS:
        for algo in PLANNERS:
            out.append(_navigate(data, file, algo=algo))
    for file in ("u_trap.txt", "maze-32-32-2.map"):
        for sensor in ("los", "ir"):
            out.append(_navigate(data, file, "--sensor", sensor))
        for mark in ("closed", "observed"):
            out.append(_navigate(data, file, "--mark-old", mark))
    for scenario in ("paper-dynamic", "paper-robot-dynamic", "paper-robot-maze"):
        for seed in ("0", "1"):
            args = ("--scenario", scenario, "--seed", seed)
            point = ("sim_time_s",) if scenario == "paper-dynamic" else ()  # (a point robot)
            out.append(Run(f"navigate {' '.join(args)}", "navigate", args, noise=point))
    for file in ("u_trap.txt", "open_field.txt"):
        out.append(_navigate(data, file, "--dynamic", "2", "--seed", "0"))
    for file in ("fig20_maze.txt", "u_trap.txt", "maze-32-32-2.map"):
        out.append(_navigate(data, file, "--robot", "diffdrive"))
    for file in ("fig20_maze.txt", "u_trap.txt", "maze-32-32-2.map"):
        out.append(_navigate(data, file, "--robot", "physics"))
    for file in ("u_trap.txt", "open_field.txt"):
        out.append(_navigate(data, file, "--clearance", "1"))
        out.append(_navigate(data, file, "--connectivity", "4"))
    drive = ("--size", "7x6", "--start", "0,0", "--heading", "E", "--goal", "6,5", "--range", "3")
    sim = (str(data / "fig20_maze.txt"), "--start", "0,0", "--heading", "E", "--pty")
    out.append(Run("drive fig20_maze", "drive", drive, sim, DRIVE_NOISE))
    faults = ("--faults", "drop=0.1,flip=0.01,dup=0.05", "--seed", "3")
    name = "drive fig20_maze, robot-sim " + " ".join(faults)
    out.append(Run(name, "drive", drive, (*sim, *faults), FAULTY_DRIVE_NOISE))
    out.append(Run("demo", "demo"))
    return out


def is_timing(key: str) -> bool:
    """A wall-clock figure: any ``*_s`` field but the simulated ones (and ``*_ms``, ``*_us``)."""
    return key.endswith(("_s", "_ms", "_us")) and key not in SIMULATED


def strip_timing(value: object) -> object:
    """``value`` without its wall-clock fields, at any depth."""
    if isinstance(value, dict):
        return {k: strip_timing(v) for k, v in value.items() if not is_timing(k)}
    if isinstance(value, list):
        return [strip_timing(v) for v in value]
    return value


def flatten(value: object, prefix: str = "") -> dict[str, object]:
    """Dicts flattened to ``a.b`` paths; lists kept whole (a trajectory is one field)."""
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: value}


def clean_stderr(text: str) -> str:
    """stderr without the numba compile notice (printed on a cold cache only, worded per tree)."""
    return "\n".join(line for line in text.splitlines() if not line.startswith("dpp: compiling"))


def _json(text: str) -> object:
    text = text.strip()
    try:
        return json.loads(text) if text else None
    except json.JSONDecodeError:
        return {"unparsed stdout": text}


def clean_table(text: str, out_dir: str) -> list[str]:
    """The demo's printed table without its timing columns (values with a ms/us/s unit)."""
    lines = []
    for raw in text.replace(out_dir, "<out>").splitlines():
        line = raw.replace("1st move", "").replace("med cycle", "")
        line = re.sub(r"\b\d+(\.\d+)?\s+(ms|us|s)\b", "", line)
        words = " ".join(line.split())
        lines.append("---" if words and set(words) == {"-"} else words)  # a rule: its width follows the table
    return lines


class Tree:
    """One source tree: how to run ``dpp`` from it."""

    def __init__(self, src: str, python: str, cache: str) -> None:
        self.env = dict(os.environ, PYTHONPATH=src, MUJOCO_GL="egl", XDG_CACHE_HOME=cache)
        self.cmd = ["nice", "-n", "10", python, "-m", "dplusplus.cli"]

    def run(self, args: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            self.cmd + args, env=self.env, capture_output=True, text=True, timeout=TIMEOUT_S, check=False
        )

    def outputs(self, run: Run) -> dict[str, object]:
        """The run's comparable outputs, flattened."""
        if run.kind == "navigate":
            proc = self.run(["navigate", *run.args, "--json"])
            doc = {"rc": proc.returncode, "json": _json(proc.stdout), "stderr": clean_stderr(proc.stderr)}
        elif run.kind == "drive":
            doc = self._drive(run)
        else:
            doc = self._demo()
        return flatten(strip_timing(doc))

    def _drive(self, run: Run) -> dict[str, object]:
        sim = subprocess.Popen(
            [*self.cmd, "robot-sim", *run.sim_args],
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            assert sim.stdout is not None
            port = sim.stdout.readline().strip()
            proc = self.run(["drive", "--port", port, *run.args, "--json"])
            sim_out, sim_err = sim.communicate(timeout=60)
        finally:
            if sim.poll() is None:
                sim.terminate()
                sim.wait()
        return {
            "rc": proc.returncode,
            "json": _json(proc.stdout),
            "stderr": clean_stderr(proc.stderr),
            "sim": {"rc": sim.returncode, "json": _json(sim_out), "stderr": clean_stderr(sim_err)},
        }

    def _demo(self) -> dict[str, object]:
        with tempfile.TemporaryDirectory() as out:
            proc = self.run(["demo", "--out", out])
            pictures = {p.name: hashlib.sha256(p.read_bytes()).hexdigest()[:16] for p in Path(out).iterdir()}
        return {
            "rc": proc.returncode,
            "table": clean_table(proc.stdout, out),
            "stderr": clean_stderr(proc.stderr),
            "pictures": dict(sorted(pictures.items())),
        }


def short(value: object, limit: int = 300) -> str:
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} chars)"


def compare(run: Run, old: dict[str, object], new: dict[str, object]) -> tuple[bool, list[str]]:
    """Whether the run is the same, and one line per differing field."""
    missing = object()
    lines, same = [], True
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, missing), new.get(key, missing)
        if a == b:
            continue
        path = key.removeprefix("json.")
        noise = any(path == n or (n.endswith(".") and path.startswith(n)) for n in run.noise)
        same = same and noise
        tag = "noise" if noise else ("simulated time" if key.split(".")[-1] in SIMULATED else "diff")
        show = [("<absent>" if v is missing else short(v)) for v in (a, b)]
        lines.append(f"    {key} [{tag}]: old {show[0]}  new {show[1]}")
    return same, lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, help="the old tree's src folder")
    parser.add_argument("--new", required=True, help="the new tree's src folder")
    parser.add_argument("--python", default=sys.executable)
    parser.add_argument("--cache-old", default="/tmp/xdg-old")
    parser.add_argument("--cache-new", default="/tmp/xdg-new")
    parser.add_argument("--only", default="", help="only runs whose name contains this")
    parser.add_argument("--list", action="store_true", help="list the runs and stop")
    args = parser.parse_args()
    selected = [r for r in runs(Path(args.new) / DATA) if args.only in r.name]
    if args.list:
        for r in selected:
            print(r.name)
        return 0
    old = Tree(args.old, args.python, args.cache_old)
    new = Tree(args.new, args.python, args.cache_new)
    counts = {"SAME": 0, "DIFF": 0}
    for run in selected:
        t0 = time.monotonic()
        outcome = ""
        try:
            old_out, new_out = old.outputs(run), new.outputs(run)
            same, lines = compare(run, old_out, new_out)
            outcome = f"rc {new_out['rc']}, {new_out.get('json.status', '-')}, "
        except (subprocess.TimeoutExpired, OSError) as exc:
            same, lines = False, [f"    error: {exc}"]
        verdict = "SAME" if same else "DIFF"
        counts[verdict] += 1
        print(f"{verdict}  {run.name}  ({outcome}{time.monotonic() - t0:.0f} s)", flush=True)
        for line in lines:
            print(line, flush=True)
    print(f"{counts['SAME']} same, {counts['DIFF']} different, of {len(selected)} runs")
    return 0 if counts["DIFF"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
