"""Time ``dpp ros2`` over loopback DDS: goal-to-plan latency, a big map in and out, many goals.

    python scripts/ros2_timing.py [--size 1024] [--big 4096] [--goals 1000] [--repeats 5]

Starts ``dpp ros2 --loopback`` (D++, the defaults) as a child process on a random
ROS_DOMAIN_ID, plays the rest of a ROS 2 system from this process (Cyclone DDS, loopback)
and prints a Markdown table (docs/ros2.md keeps the figures with their commit and machine).
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time

import numpy as np

from dplusplus.ros import convert, dds
from dplusplus.ros.participant import Participant, wait_for
from dplusplus.world.grid import BLOCKED, Grid


def field(size: int, seed: int) -> Grid:
    """A size x size map at 0.05 m: free, with 8x8-cell blocks over a tenth of it."""
    rng = np.random.default_rng(seed)
    blocks = rng.random((size // 8, size // 8)) < 0.1
    state = np.kron(blocks, np.ones((8, 8), dtype=bool)).astype(np.uint8) * BLOCKED
    state[-16:, :16] = 0  # the lower-left corner, around the origin: free on every size
    return convert.with_geometry(Grid(state), resolution=0.05)


def initial(grid: Grid, cell: tuple[int, int]) -> object:
    ps = convert.pose_stamped(grid, cell)
    return dds.make(
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        header=ps.header,
        pose=dds.make("geometry_msgs/msg/PoseWithCovariance", pose=ps.pose),
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--big", type=int, default=4096)
    ap.add_argument("--goals", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5, help="updates of the big map (medians reported)")
    a = ap.parse_args()
    domain = random.randint(1, 200)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    node = subprocess.Popen(
        [sys.executable, "-m", "dplusplus.cli", "ros2", "--loopback"], env=env, stderr=subprocess.PIPE
    )
    try:
        p = Participant("timing", domain=domain, loopback=True)
        w_map = p.writer("map", "nav_msgs/msg/OccupancyGrid", dds.LATCHED)
        w_init = p.writer("initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped")
        w_goal = p.writer("goal_pose", "geometry_msgs/msg/PoseStamped")
        r_plan = p.reader("plan", "nav_msgs/msg/Path")
        assert wait_for(
            lambda: w_map.matched() and w_init.matched() and w_goal.matched() and r_plan.matched(), 60
        ), "the node was not discovered"
        grid = field(a.size, 1)
        w_map.write(convert.occupancy_grid(grid))
        w_init.write(initial(grid, (2, a.size - 3)))
        free = np.argwhere(grid.state == 0)[:, ::-1]
        rng = np.random.default_rng(2)

        def answered(sent_ns: int, timeout: float = 10.0) -> float | None:
            """Seconds from now to the first plan stamped after ``sent_ns``."""
            t0 = time.perf_counter()
            got = wait_for(
                lambda: any(
                    m.header.stamp.sec * 10**9 + m.header.stamp.nanosec >= sent_ns for m in r_plan.take()
                ),
                timeout,
            )
            return time.perf_counter() - t0 if got else None

        # the first goal: the node's map and pose are in once it answers
        w_goal.write(convert.pose_stamped(grid, tuple(free[-1])))
        assert answered(time.time_ns() - 10**9, 60) is not None, "no first plan"
        latencies, lost = [], 0
        for i in range(a.goals):
            goal = tuple(int(v) for v in free[rng.integers(len(free))])
            r_plan.take()
            sent = time.time_ns()
            t0 = time.perf_counter()
            w_goal.write(convert.pose_stamped(grid, goal, stamp_ns=sent))
            got = answered(sent)
            if got is None:
                lost += 1
            else:
                latencies.append(time.perf_counter() - t0)
            if i % 100 == 0:
                print(
                    f"goal {i}: {latencies[-1] * 1e3 if latencies else float('nan'):.1f} ms", file=sys.stderr
                )
        lat = np.asarray(latencies) * 1e3
        print(
            f"| goal -> first /plan, {a.size}x{a.size}, D++ R=10 | median {np.median(lat):.1f} ms, "
            f"p95 {np.percentile(lat, 95):.1f} ms, max {lat.max():.1f} ms |"
        )
        print(f"| goals answered | {len(latencies)} of {a.goals} ({lost} lost) |")
        # a big map: published here, taken in by a second node in this process (its grid is
        # there to see); first of its size, then two updates of it as a SLAM node sends them
        # (a 64x64 patch changed)
        import threading

        from dplusplus.ros.node import NodeOptions, PlanNode

        listener = PlanNode(Participant("listener", domain=domain, loopback=True), NodeOptions())
        stop = threading.Event()
        spinner = threading.Thread(target=listener.run, args=(stop,), daemon=True)
        spinner.start()
        assert wait_for(lambda: listener.r_map.matched() >= 1 and listener.maps >= 1, 30)
        big = field(a.big, 3)
        runs: dict[str, list[float]] = {k: [] for k in ("ser", "de", "write", "in")}
        for update in range(1 + a.repeats):
            if update:
                state = big.state.copy()
                row = (100 * update) % (a.big - 64)
                state[row : row + 64, 200:264] ^= BLOCKED
                big = convert.with_geometry(Grid(state), resolution=0.05)
            msg = convert.occupancy_grid(big)
            t0 = time.perf_counter()
            ser = dds.to_dds(msg).serialize()
            t_ser = time.perf_counter() - t0
            t0 = time.perf_counter()
            dds.from_dds(
                dds.dds_type("nav_msgs/msg/OccupancyGrid").deserialize(ser), "nav_msgs/msg/OccupancyGrid"
            )
            t_de = time.perf_counter() - t0
            maps = listener.maps
            t0 = time.perf_counter()
            w_map.write(msg)
            t_write = time.perf_counter() - t0
            got = wait_for(lambda maps=maps: listener.maps > maps, 30)
            t_in = time.perf_counter() - t0
            same = bool(got) and listener.grid is not None and np.array_equal(listener.grid.state, big.state)
            if update:
                for key, value in zip(runs, (t_ser, t_de, t_write, t_in), strict=True):
                    runs[key].append(value * 1e3)
            print(
                f"| {a.big}x{a.big} map {'first' if not update else f'update {update}'} ({len(ser) / 1e6:.1f} MB): serialise {t_ser * 1e3:.0f} ms, "
                f"deserialise {t_de * 1e3:.0f} ms; write() {t_write * 1e3:.0f} ms; write() to the "
                f"node's grid {'lost' if not got else f'{t_in * 1e3:.0f} ms'}, cells equal: {same} |"
            )
        if a.repeats:
            med = {k: float(np.median(v)) for k, v in runs.items()}
            print(
                f"| {a.big}x{a.big} map, median of {a.repeats} updates | serialise {med['ser']:.0f} ms, "
                f"deserialise {med['de']:.0f} ms, write() {med['write']:.0f} ms, write() to the node's "
                f"grid {med['in']:.0f} ms (load average {os.getloadavg()[0]:.1f}) |"
            )
        stop.set()
        spinner.join(timeout=30)
        listener.p.close()
        p.close()
    finally:
        node.terminate()
        node.wait(timeout=30)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
