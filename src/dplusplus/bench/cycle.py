"""``dpp bench cycle``: how long one D++ cycle takes, against R and map size.

* cycle time (median, p99) against the DETECTIVE RANGE R from 1 to 300, on a
  1024x1024 map with 20% random obstacles, and the largest R whose median
  cycle fits the paper's 20 ms (its Fig. 15 question);
* cycle time at R = 15 against the map size, 128x128 to 8192x8192;
* peak memory (RSS) of a whole D++ navigation run against the map size, each
  size in a fresh process so the peaks do not mix.

The robot drives from the lower-left corner towards the upper-right one in
unknown terrain with a window sensor of its own range; cycles are the real
ones of that run (widening included).

Each sweep runs in ``ROUNDS`` interleaved rounds (every R, or every size, once
per round; ``--quick``: ``ROUNDS_QUICK``), and a row reports the round with
the lowest median, with every round's median beside it: a shared machine's
speed drifts over minutes, and a slow spell then reaches all R and sizes
alike instead of whichever ran in it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal, TypedDict, TypeVar

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from ..outputs import save_figure
from .common import dpp_cycles, random_grid
from .report import BenchContext, Row, SuiteResult, Target, markdown_table

CYCLE_BUDGET_S = 20e-3
R_FULL = (1, 2, 3, 5, 8, 10, 15, 20, 30, 50, 75, 100, 150, 200, 250, 300)
R_QUICK = (1, 5, 15, 50)
SIZES_FULL = (128, 256, 512, 1024, 2048, 4096, 8192)
SIZES_QUICK = (128, 512)
ROUNDS = 3
ROUNDS_QUICK = 1


def _cycles_for(r: int, quick: bool) -> int:
    # Enough cycles for a stable median; fewer for the slow, wide windows.
    base = 30 if quick else 200
    return max(12, min(base, int(base * 15 / max(r, 15))))


# VmHWM (this address space's peak RSS), not ru_maxrss: Linux carries ru_maxrss
# over fork and exec, so a child would report its parent's peak.
_RSS_CHILD = """
import json, sys
import numpy as np
from dplusplus.bench.common import dpp_cycles, random_grid
size, cycles = int(sys.argv[1]), int(sys.argv[2])
c = dpp_cycles(random_grid(size), 15, cycles)
hwm = next(l for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(json.dumps({"peak_rss_mb": int(hwm.split()[1]) / 1024, "median_s": float(np.median(c))}))
"""


def peak_rss_mb(size: int, cycles: int) -> float:
    """Peak RSS (MiB) of a fresh process that builds a ``size`` map and runs D++ on it."""
    p = subprocess.run(
        [sys.executable, "-c", _RSS_CHILD, str(size), str(cycles)], capture_output=True, text=True, check=True
    )
    return float(json.loads(p.stdout.strip().splitlines()[-1])["peak_rss_mb"])


_K = TypeVar("_K")
Times = NDArray[np.float64]  # one run's cycle times (s)


class Figures(TypedDict):
    """A row's figures, from the round with the lowest median (see :func:`_row`)."""

    cycles: int
    median_s: float
    p99_s: float
    rounds: int
    round_medians_s: list[float]


def _rounds(
    keys: Sequence[_K], rounds: int, desc: str, ctx: BenchContext, measure: Callable[[_K], Times]
) -> dict[_K, list[Times]]:
    """``measure(key)`` (an array of cycle times) for every key, in ``rounds``
    interleaved rounds; returns ``{key: [times of each round]}``."""
    out: dict[_K, list[Times]] = {k: [] for k in keys}
    with tqdm(total=rounds * len(keys), desc=desc, file=sys.stderr, disable=ctx.tqdm_disable) as bar:
        for _ in range(rounds):
            for k in keys:
                out[k].append(measure(k))
                bar.update()
    return out


def size_rounds(sizes: Sequence[int], rounds: int, cycles: int, ctx: BenchContext) -> dict[int, list[Times]]:
    """D++'s cycle times at R = 15 on a random map of each size, in ``rounds``
    interleaved rounds (see :func:`_rounds`).

    The maps live only while this runs, so none is held during the memory sweep.
    """
    grids = {s: random_grid(s) for s in sizes}
    return _rounds(sizes, rounds, "cycle vs size", ctx, lambda s: dpp_cycles(grids[s], 15, cycles))


def _row(runs: list[Times]) -> Figures:
    """A row's figures: median and p99 of the round with the lowest median."""
    medians = [float(np.median(c)) for c in runs]
    best = runs[int(np.argmin(medians))]
    return {
        "cycles": int(best.size),
        "median_s": min(medians),
        "p99_s": float(np.percentile(best, 99)),
        "rounds": len(runs),
        "round_medians_s": medians,
    }


def run(ctx: BenchContext) -> SuiteResult:
    """Time D++'s cycles against R and against map size, and a run's peak memory against map size.

    Each size's memory is measured in a fresh process, after one throw-away run that compiles the kernels.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    ranges = R_QUICK if ctx.quick else R_FULL
    sizes = SIZES_QUICK if ctx.quick else SIZES_FULL
    rows: list[Row] = []

    rounds = ROUNDS_QUICK if ctx.quick else ROUNDS

    # 1. Against R, on one map.
    map_size = 256 if ctx.quick else 1024
    grid = random_grid(map_size)
    runs = _rounds(
        ranges, rounds, "cycle vs R", ctx, lambda r: dpp_cycles(grid, r, _cycles_for(r, ctx.quick))
    )
    by_r = {r: _row(runs[r]) for r in ranges}
    for r in ranges:
        rows.append({"sweep": "range", "range": r, "size": map_size, "density": 0.2, "seed": 0, **by_r[r]})
    fits = [r for r in ranges if by_r[r]["median_s"] <= CYCLE_BUDGET_S]
    largest = max(fits) if fits else None

    # 2. Against map size, at R = 15.
    runs = size_rounds(sizes, rounds, 60 if ctx.quick else 300, ctx)
    by_size = {s: _row(runs[s]) for s in sizes}
    for s in sizes:
        rows.append({"sweep": "size", "range": 15, "size": s, "density": 0.2, "seed": 0, **by_size[s]})

    # 3. Peak memory against map size, one fresh process per size (after one
    # throw-away run, so no child pays for compiling the kernels).
    peak_rss_mb(sizes[0], 2)
    rss: dict[int, float] = {}
    for s in tqdm(sizes, desc="memory vs size", file=sys.stderr, disable=ctx.tqdm_disable):
        rss[s] = peak_rss_mb(s, 20)
        rows.append(
            {"sweep": "memory", "range": 15, "size": s, "density": 0.2, "seed": 0, "peak_rss_mb": rss[s]}
        )

    def us(row: Figures, field: Literal["median_s", "p99_s"]) -> str:
        return f"{row[field] * 1e6:.1f} us"

    def medians(row: Figures) -> str:
        return ", ".join(f"{m * 1e6:.1f}" for m in row["round_medians_s"])

    table = "\n\n".join(
        [
            markdown_table(
                ["R", "median cycle", "p99 cycle", "fits 20 ms", "each round's median (us)"],
                [
                    [
                        r,
                        us(v, "median_s"),
                        us(v, "p99_s"),
                        "yes" if v["median_s"] <= CYCLE_BUDGET_S else "no",
                        medians(v),
                    ]
                    for r, v in by_r.items()
                ],
            ),
            markdown_table(
                ["map", "median cycle (R=15)", "p99", "each round's median (us)", "peak RSS of the run"],
                [
                    [f"{s}x{s}", us(v, "median_s"), us(v, "p99_s"), medians(v), f"{rss[s]:.0f} MiB"]
                    for s, v in by_size.items()
                ],
            ),
            (
                f"Median and p99 are those of the round with the lowest median, of {rounds} "
                "interleaved rounds."
                if rounds > 1
                else "Median and p99 of one round."
            ),
        ]
    )
    small, big = sizes[0], sizes[-1]
    ratio = by_size[big]["median_s"] / by_size[small]["median_s"]
    r15 = by_r.get(15, by_size[small])["median_s"]
    want_r = min(250, max(ranges))  # --quick tries R up to 50 only: then every R must fit
    targets = [
        Target("D++ R=15 median cycle < 50 us", r15 < 50e-6, f"{r15 * 1e6:.1f} us"),
        Target(
            f"largest R with median cycle <= 20 ms is >= {want_r}",
            largest is not None and largest >= want_r,
            f"R = {largest}" + ("" if ctx.quick else f" (of {', '.join(map(str, ranges))})"),
        ),
        Target(f"cycle on {big}x{big} within 1.2x of {small}x{small}", ratio <= 1.2, f"{ratio:.2f}x"),
        Target(f"{big}x{big} navigation under 2 GB in all", rss[big] < 2048, f"{rss[big]:.0f} MiB"),
    ]
    plots = _plots(ctx, by_r, by_size, rss)
    return SuiteResult(
        "cycle",
        rows,
        table,
        targets,
        plots,
        {"largest_range_within_20ms": largest, "map_for_range_sweep": map_size},
    )


def _plots(
    ctx: BenchContext, by_r: dict[int, Figures], by_size: dict[int, Figures], rss: dict[int, float]
) -> list[Path]:
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    out = ctx.out_dir
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    rs = list(by_r)
    ax.plot(rs, [by_r[r]["median_s"] * 1e3 for r in rs], "o-", label="median")
    ax.plot(rs, [by_r[r]["p99_s"] * 1e3 for r in rs], "s--", label="p99", alpha=0.7)
    ax.axhline(CYCLE_BUDGET_S * 1e3, color="red", lw=1, label="20 ms cycle")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("detective range R (cells)")
    ax.set_ylabel("D++ cycle time (ms)")
    ax.set_title("D++ cycle time against R (20% random obstacles)")
    ax.legend()
    fig.tight_layout()
    paths.append(out / "cycle-vs-range.png")
    save_figure(fig, paths[-1], "dpp bench", dpi=110)
    plt.close(fig)

    fig, ax1 = plt.subplots(figsize=(6, 4))
    ss = list(by_size)
    ax1.plot(ss, [by_size[s]["median_s"] * 1e6 for s in ss], "o-", label="median cycle, R = 15")
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("map side (cells)")
    ax1.set_ylabel("cycle time (us)")
    ax1.set_ylim(bottom=0)
    ax2 = ax1.twinx()
    ax2.plot(ss, [rss[s] for s in ss], "s--", color="gray", label="peak RSS")
    ax2.set_ylabel("peak RSS of the run (MiB)")
    ax1.set_title("D++ cycle time and memory against map size")
    fig.legend(loc="upper left", bbox_to_anchor=(0.12, 0.88))
    fig.tight_layout()
    paths.append(out / "cycle-vs-size.png")
    save_figure(fig, paths[-1], "dpp bench", dpi=110)
    plt.close(fig)
    return paths
