"""``dpp bench startup``: how long the command line takes, as a new user meets it.

Every run is a fresh ``python -m dplusplus.cli`` process (what the ``dpp``
script runs), timed from launch to exit:

* ``dpp plan`` on a 5x5 map with an empty numba cache folder, as the first
  run after an install (numba compiles the kernels it needs), and whether it
  says so on stderr, once;
* the same with that folder filled (every later run);
* ``dpp --help``, a missing map file and a bad option: inputs that need no
  kernel, so no numba import (checked with ``python -X importtime``).

The cache folder is a temporary ``NUMBA_CACHE_DIR``, so the user's own cache
is neither used nor touched.  Each case is run several times and the median
wall time is judged; the processes' CPU time (user + system) is reported
beside it, since on a busy machine the wall time also holds the waiting.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .._numba_cache import NOTICE
from ..outputs import write_text
from .report import BenchContext, Row, SuiteResult, Target, markdown_table

FIRST_PLAN_S = 10.0
WARM_PLAN_S = 0.5
NO_KERNEL_S = 0.25
REPS = {"cold": 3, "warm": 7}
REPS_QUICK = {"cold": 1, "warm": 3}
MAP = "\n".join(["....."] * 5) + "\n"


@dataclass
class Run:
    """One timed ``dpp`` process.

    Attributes
    ----------
    wall_s, cpu_s : float
        Wall time, and the CPU time of the child process.
    code : int
        Its exit code.
    stderr : str
        What it wrote on stderr.
    """

    wall_s: float
    cpu_s: float
    code: int
    stderr: str


def _env(cache: Path) -> dict[str, str]:
    """The environment of a child: this process's, this copy of the package first, a given cache."""
    import dplusplus

    src = str(Path(dplusplus.__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
    env["NUMBA_CACHE_DIR"] = str(cache)
    env.pop("DPP_DEBUG", None)
    return env


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_cli(args: list[str], cache: Path, python_flags: tuple[str, ...] = ()) -> Run:
    """One fresh ``python -m dplusplus.cli ARGS`` process: wall and CPU time, exit code, stderr."""
    cmd = [sys.executable, *python_flags, "-m", "dplusplus.cli", *args]
    cpu0, t0 = _cpu_children(), time.perf_counter()
    p = subprocess.run(
        cmd, env=_env(cache), capture_output=True, text=True, check=False, stdin=subprocess.DEVNULL
    )
    wall = time.perf_counter() - t0
    return Run(wall, _cpu_children() - cpu0, p.returncode, p.stderr)


def imported_modules(args: list[str], cache: Path) -> set[str]:
    """The modules a ``dpp ARGS`` process imports (from ``-X importtime``)."""
    r = run_cli(args, cache, ("-X", "importtime"))
    names = set()
    for line in r.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            names.add(line.rsplit("|", 1)[1].strip())
    return names


def _row(case: str, command: str, cache: str, runs: list[Run]) -> Row:
    walls = [r.wall_s for r in runs]
    return {
        "case": case,
        "command": command,
        "cache": cache,
        "runs": len(runs),
        "median_s": statistics.median(walls),
        "min_s": min(walls),
        "max_s": max(walls),
        "median_cpu_s": statistics.median(r.cpu_s for r in runs),
        "exit_codes": sorted({r.code for r in runs}),
    }


def run(ctx: BenchContext) -> SuiteResult:
    """Time fresh ``dpp`` processes: the first plan with an empty kernel cache, later plans, and inputs that
    need no kernel.

    Also checks that the first run says on stderr that it compiles, once, and that the inputs needing no
    kernel import no numba.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    reps = REPS_QUICK if ctx.quick else REPS
    rows: list[Row] = []
    targets: list[Target] = []
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="dpp-startup-") as tmp:
        tmp_path = Path(tmp)
        map_path = tmp_path / "5x5.txt"
        write_text(map_path, MAP, "dpp bench")
        plan = ["plan", str(map_path), "--start", "0,0", "--goal", "4,4"]
        warm_cache = tmp_path / "cache-warm"

        def shown(args: list[str]) -> str:
            return " ".join(["dpp", *(Path(a).name if a.startswith(tmp) else a for a in args)])

        # 1. The first run after an install: an empty cache folder each time.
        cold = [
            run_cli(plan, warm_cache if i == 0 else tmp_path / f"cache-cold-{i}") for i in range(reps["cold"])
        ]
        rows.append(_row("first plan", shown(plan), "empty", cold))
        notices = [r.stderr.count(NOTICE) for r in cold]

        # 2. Every later run, and the inputs that need no kernel.
        warm = {
            "warm plan": plan,
            "--help": ["--help"],
            "missing file": ["plan", str(tmp_path / "no-such.map"), "--start", "0,0", "--goal", "1,1"],
            "bad option": ["plan", "--no-such-option"],
        }
        runs: dict[str, list[Run]] = {k: [] for k in warm}
        for _ in range(reps["warm"]):  # interleaved, so a slow spell reaches every case
            for case, args in warm.items():
                runs[case].append(run_cli(args, warm_cache))
        for case, args in warm.items():
            rows.append(_row(case, shown(args), "warm", runs[case]))
        numba_in = {
            case: "numba" in imported_modules(warm[case], warm_cache)
            for case in ("--help", "missing file", "bad option")
        }
    load_after = os.getloadavg()

    by_case = {r["case"]: r for r in rows}
    first = by_case["first plan"]
    targets.append(
        Target(
            f"first `dpp plan` (empty cache) <= {FIRST_PLAN_S:g} s",
            first["median_s"] <= FIRST_PLAN_S and first["exit_codes"] == [0],
            f"{first['median_s']:.2f} s",
            f"CPU {first['median_cpu_s']:.2f} s",
        )
    )
    targets.append(
        Target(
            "first `dpp plan` says once on stderr that it compiles",
            all(n == 1 for n in notices),
            f"notice lines per run: {notices}",
        )
    )
    quiet = all(NOTICE not in r.stderr for r in runs["warm plan"])
    w = by_case["warm plan"]
    targets.append(
        Target(
            f"warm `dpp plan` <= {WARM_PLAN_S:g} s",
            w["median_s"] <= WARM_PLAN_S and w["exit_codes"] == [0] and quiet,
            f"{w['median_s']:.3f} s",
            f"CPU {w['median_cpu_s']:.3f} s" + ("" if quiet else "; printed the compile notice"),
        )
    )
    for case, code in (("--help", 0), ("missing file", 2), ("bad option", 2)):
        r = by_case[case]
        targets.append(
            Target(
                f"`dpp {case}` <= {NO_KERNEL_S:g} s, no numba import",
                r["median_s"] <= NO_KERNEL_S and r["exit_codes"] == [code] and not numba_in[case],
                f"{r['median_s']:.3f} s",
                f"CPU {r['median_cpu_s']:.3f} s; numba " + ("imported" if numba_in[case] else "not imported"),
            )
        )

    table = markdown_table(
        ["case", "command", "cache", "runs", "median s", "min s", "max s", "median CPU s", "exit"],
        [
            [
                r["case"],
                f"`{r['command']}`",
                r["cache"],
                r["runs"],
                f"{r['median_s']:.3f}",
                f"{r['min_s']:.3f}",
                f"{r['max_s']:.3f}",
                f"{r['median_cpu_s']:.3f}",
                ",".join(map(str, r["exit_codes"])),
            ]
            for r in rows
        ],
    )
    loads = f"load average {load_before[0]:.2f} before, {load_after[0]:.2f} after, on {os.cpu_count()} CPUs"
    return SuiteResult(
        "startup",
        rows,
        table + f"\n\n{loads}",
        targets,
        extra={
            "loadavg_before": load_before,
            "loadavg_after": load_after,
            "notices": notices,
            "numba_imported": numba_in,
        },
    )
