"""Time every D++M cycle of the ``unknown`` suite's 96 problems, by wall clock and CPU clock.

Runs the problems one after another in one process (R = 10, window sensor S = 10, the
planner's defaults unless ``--budget`` is given) and prints the worst cycles with their
cells closed and page faults, so that a slow cycle can be told from a preempted one.
``--no-gc`` turns Python's garbage collector off for the run.

    PYTHONPATH=src .venv/bin/python scripts/dppm_cycles.py [--budget N] [--no-gc] [--problems N] [--dppm JSON]
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import time

import numpy as np

from dplusplus.bench.common import movingai_dir, movingai_missing
from dplusplus.bench.unknown import _grid, make_tasks
from dplusplus.planners.dppm import DEFAULT_BUDGET, DPlusPlusM
from dplusplus.sensing.sensors import WindowSensor
from dplusplus.simulation.navigate import navigate, prepare_run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=DEFAULT_BUDGET)
    ap.add_argument("--no-gc", action="store_true")
    ap.add_argument("--problems", type=int, default=None, help="problems per map (default: the suite's 12)")
    ap.add_argument("--dppm", default="{}", metavar="JSON", help="more DPlusPlusM options as a JSON object")
    args = ap.parse_args()
    try:
        options = json.loads(args.dppm)
        DPlusPlusM(10, **options)
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        ap.error(f"--dppm: {exc}")
    root = movingai_dir()
    if root is None:
        raise SystemExit(f"Moving AI data not found: {movingai_missing()}")
    tasks = [
        t for t in make_tasks(root, problems_per_map=args.problems) if t["planner"] == "dstar-lite"
    ]  # one row per problem
    rows: list[tuple[int, int, int, int, int]] = []  # wall ns, cpu ns, cells, faults, task

    class Timed(DPlusPlusM):
        def decide(self, knowledge, robot, changed=None):
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            d = super().decide(knowledge, robot, changed)
            w1, c1 = time.perf_counter_ns(), time.thread_time_ns()
            f1 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            rows.append((w1 - w0, c1 - c0, d.closed, f1 - f0, task))
            return d

    if args.no_gc:
        gc.disable()
    for task, t in enumerate(tasks):  # noqa: B007 - Timed.decide reads task
        navigate(
            _grid(str(root), t["map"]),
            tuple(t["start"]),
            tuple(t["goal"]),
            Timed(10, budget=args.budget, **options),
            WindowSensor(10),
            max_steps=t["max_steps"],
            before_clock=prepare_run,
        )
    a = np.array(rows, dtype=np.int64)
    wall, cpu = a[:, 0] / 1e6, a[:, 1] / 1e6
    print(
        f"{len(a)} cycles: worst wall {wall.max():.2f} ms, p99 {np.percentile(wall, 99) * 1e3:.0f} us, "
        f"p99.9 {np.percentile(wall, 99.9) * 1e3:.0f} us, {int((wall > 2).sum())} over 2 ms; "
        f"largest CPU {cpu.max():.2f} ms, {int((cpu > 2).sum())} over 2 ms; "
        f"most cells in a cycle {int(a[:, 2].max())}"
    )
    for k in np.argsort(-wall)[:5]:
        print(
            f"  wall {wall[k]:.2f} ms, CPU {cpu[k]:.2f} ms, {a[k, 2]} cells, {a[k, 3]} page faults, "
            f"{tasks[a[k, 4]]['map']} #{tasks[a[k, 4]]['index']}"
        )


if __name__ == "__main__":
    main()
