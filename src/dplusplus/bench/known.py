"""``dpp bench known``: our A* and Dijkstra against other grid search libraries.

On Moving AI maps of every family folder and every distinct map size in the
data folder (one map per family and size: the first by name), a fixed sample
of each map's scenario problems (spread evenly over the buckets, the longest
problem always included) is solved by

* ``dpp-astar`` / ``dpp-dijkstra``: :class:`~dplusplus.planners.optimal.GridSearch`
  (``plan_many``: the map is copied into the search buffer once per map; that
  copy is reported as ``build_s``, the per-problem time is the search);
* ``pyastar2d``: ``pyastar2d.astar_path(weights, allow_diagonal=True)`` (C++).
  Its diagonal steps cost the cell weight (1), like orthogonal ones, and it
  cuts corners, so its paths are generally *not* optimal for the Moving AI
  octile metric: we report how many are, and how many cut a corner;
* ``pathfinding-astar``: python-pathfinding's ``AStarFinder`` with
  ``DiagonalMovement.only_when_no_obstacle`` (no corner cutting, octile
  heuristic; pure Python; its per-query grid cleanup is part of its time).
  Its queries run within the rounds of ours and pyastar2d's, a share of its
  budget after each round (``run_astar_side_by_side``), so that the machine's
  drift reaches both sides of the ratio alike;
* ``scipy-dijkstra``: ``scipy.sparse.csgraph.dijkstra`` from the start on the
  8-connected, no-corner-cutting CSR graph of the map, built with vectorised
  numpy once per map (``build_s``).  scipy has no early exit at a target: it
  settles every reachable cell.  Its ``time_s`` is query + build (the graph
  build charged to every problem, as for a single query on a fresh map);
* ``networkx-astar`` / ``networkx-dijkstra``: ``astar_path`` (octile
  heuristic) and ``dijkstra_path`` on a ``DiGraph`` built once per map from
  the same CSR graph (build reported apart, not in ``time_s``).  networkx is
  slow and memory hungry: only maps up to ``NX_MAX_CELLS`` cells and at most
  ``NX_MAX_PROBLEMS`` problems per map.

Optimality: the octile length of the returned path (or the returned cost, for
scipy) against the ``.scen`` optimum, within 0.01.  The slow peers get a time
budget per map (``BUDGETS_S``): they run the sampled problems in a spread
order (longest first, then evenly over the sample) and stop once the budget
is spent, so each row says how many ran.  ``--quick``: 2 maps, 3 problems,
and only the fast peers (ours, pyastar2d, scipy).
"""

from __future__ import annotations

import gc
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NotRequired, TypedDict, TypeVar

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from ..extras import install_hint
from ..outputs import save_figure
from ..planners.optimal import GridSearch
from ..planners.warmup import warm_up
from ..world.grid import Grid, MapError
from ..world.moves import SQRT2, path_length
from ..world.movingai import ScenProblem, read_movingai_map, spread_evenly
from .common import GET_DATA, available, corner_cuts, movingai_dir, movingai_missing
from .report import BenchContext, Row, SuiteResult, Target, fmt_ms, markdown_table

_T = TypeVar("_T")


class Query(TypedDict):
    """One peer's answer to one problem."""

    query_s: float
    expanded: int | None  # None: the library gives no count
    length: float | None  # None: no path
    corner_cuts: int | None  # None: no path to check (scipy gives distances only)
    repeats: int
    own_cost: NotRequired[float | None]  # pyastar2d's own path cost


#: (per-map build time in s, (problem index, its query) per problem run)
Runs = tuple[float, list[tuple[int, Query]]]
#: {map: {"size", "cells", "n", "peers": {peer: figures}}} (see :func:`summarise`), JSON
Summary = dict[str, dict[str, Any]]
#: {map: {ratio name: value}} (see :func:`compare`)
Ratios = dict[str, dict[str, float | None]]

SUITE = "known"
N_PROBLEMS = 20
N_PROBLEMS_QUICK = 3
QUICK_MAPS = ("dao/arena.map", "bg512/AR0011SR.map")
TOLERANCE = 0.01
FAST_REPEATS = 3  # ours and pyastar2d: each problem timed 3 times, the minimum kept
#: per-map budget (s of query time) for the slow peers; at least one problem always runs
BUDGETS_S = {"scipy-dijkstra": 5.0, "pathfinding-astar": 4.0, "networkx-astar": 3.0, "networkx-dijkstra": 3.0}
NX_MAX_CELLS = 70_000
NX_MAX_PROBLEMS = 5
PYASTAR_TARGET_RATIO = 1.0
PATHFINDING_TARGET_SPEEDUP = 100.0

PEERS = (
    "dpp-astar",
    "dpp-dijkstra",
    "pyastar2d",
    "pathfinding-astar",
    "scipy-dijkstra",
    "networkx-astar",
    "networkx-dijkstra",
)
FAST_PEERS = ("dpp-astar", "dpp-dijkstra", "pyastar2d", "scipy-dijkstra")
ALGO = {
    "dpp-astar": "astar",
    "dpp-dijkstra": "dijkstra",
    "pyastar2d": "astar",
    "pathfinding-astar": "astar",
    "scipy-dijkstra": "dijkstra",
    "networkx-astar": "astar",
    "networkx-dijkstra": "dijkstra",
}

# (dx, dy) of the 8 moves, orthogonal first.
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass(frozen=True)
class MapCase:
    """One Moving AI map of the suite, with its scenario file and its size."""

    family: str
    name: str  # e.g. "street/Berlin_0_1024"
    map_path: Path
    scen_path: Path
    width: int
    height: int

    @property
    def cells(self) -> int:
        """The number of cells, width times height."""
        return self.width * self.height

    @property
    def size(self) -> str:
        """The size as ``WIDTHxHEIGHT``, as the tables show it."""
        return f"{self.width}x{self.height}"


# -- which maps and problems ----------------------------------------------------
def _scen_for(map_path: Path) -> Path | None:
    stem = map_path.name[:-4]
    for cand in (
        map_path.with_name(map_path.name + ".scen"),
        map_path.with_name(stem + "-even-1.scen"),
        map_path.with_name(stem + "-random-1.scen"),
    ):
        if cand.is_file():
            return cand
    return None


def discover_maps(root: Path) -> list[MapCase]:
    """One map per (family folder, distinct size), the first by name; every map
    needs a scenario file beside it (``X.map.scen``, else ``X-even-1.scen``).
    A map that does not read is left out."""
    cases = []
    for fam in sorted(p for p in root.iterdir() if p.is_dir()):
        seen = set()
        for mp in sorted(fam.glob("*.map")):
            scen = _scen_for(mp)
            if scen is None:
                continue
            try:
                grid = read_movingai_map(mp)
            except MapError:
                continue
            size = (grid.width, grid.height)
            if size in seen:
                continue
            seen.add(size)
            cases.append(MapCase(fam.name, f"{fam.name}/{mp.stem}", mp, scen, *size))
    cases.sort(key=lambda c: (c.cells, c.name))
    return cases


def quick_maps(cases: list[MapCase]) -> list[MapCase]:
    """The two maps of a ``--quick`` run: those of ``QUICK_MAPS`` found, else the smallest others, smallest
    first."""
    by_rel = {f"{c.family}/{c.map_path.name}": c for c in cases}
    chosen = [by_rel[m] for m in QUICK_MAPS if m in by_rel]
    for c in cases:  # fall back to the smallest others
        if len(chosen) >= 2:
            break
        if c not in chosen:
            chosen.append(c)
    return sorted(chosen[:2], key=lambda c: (c.cells, c.name))


def sample_problems(problems: list[ScenProblem], n: int) -> list[ScenProblem]:
    """``n`` problems spread evenly over the buckets (sorted by bucket, then
    length), the longest problem of the file always included."""
    if not problems:
        return []
    order = sorted(problems, key=lambda p: (p.bucket, p.optimal, p.index))
    chosen = [order[i] for i in spread_evenly(len(order), n)]
    longest = max(problems, key=lambda p: (p.optimal, p.index))
    if longest not in chosen:
        chosen[-1] = longest
    return sorted(chosen, key=lambda p: (p.optimal, p.index))


def spread_order(n: int) -> list[int]:
    """Indices 0..n-1 (sample sorted by length): the last (longest) first, then
    0, then ever finer halvings, so a run cut short by a budget still covers
    the range of lengths."""
    if n <= 0:
        return []
    out, seen = [n - 1], {n - 1}
    k = 1
    while len(out) < n:
        # k + 1 points evenly spread: the k points of the previous level and one between each pair
        for i in spread_evenly(n, k + 1):
            if i not in seen:
                seen.add(i)
                out.append(i)
        k *= 2
    return out


# -- graph construction for scipy / networkx ---------------------------------------
def grid_csr(state: NDArray[np.uint8]) -> Any:
    """The 8-connected, no-corner-cutting graph of the free cells as a CSR matrix
    (node ``y * width + x``; orthogonal edges 1, diagonal sqrt 2), built with
    vectorised numpy (no Python loop over cells)."""
    import scipy.sparse as sp

    h, w = state.shape
    free = np.zeros((h + 2, w + 2), dtype=bool)
    free[1:-1, 1:-1] = state == 0
    core = free[1:-1, 1:-1]
    masks = []
    for dx, dy in _MOVES:
        m = core & free[1 + dy : h + 1 + dy, 1 + dx : w + 1 + dx]
        if dx and dy:
            m &= free[1 : h + 1, 1 + dx : w + 1 + dx] & free[1 + dy : h + 1 + dy, 1 : w + 1]
        masks.append(m)
    mask = np.stack(masks, axis=-1)  # (h, w, 8), row-major = CSR row order
    offsets = np.array([dy * w + dx for dx, dy in _MOVES], dtype=np.int32)
    costs = np.array([SQRT2 if dx and dy else 1.0 for dx, dy in _MOVES])
    node = np.arange(h * w, dtype=np.int32).reshape(h, w, 1)
    indices = (node + offsets)[mask]
    data = np.broadcast_to(costs, mask.shape)[mask]
    indptr = np.zeros(h * w + 1, dtype=np.int32)
    np.cumsum(mask.sum(axis=2, dtype=np.int32).ravel(), out=indptr[1:])
    return sp.csr_matrix((data, indices, indptr), shape=(h * w, h * w))


# -- the peers ------------------------------------------------------------------------
def _check_path(state: NDArray[np.uint8], xy: NDArray[np.int64] | None) -> tuple[float | None, int | None]:
    if xy is None or len(xy) == 0:
        return None, None
    length = path_length(np.ascontiguousarray(xy, dtype=np.int64))
    return length, corner_cuts(state, xy) if len(xy) > 1 else 0


def _budgeted(
    probs: list[ScenProblem], budget: float | None, solve: Callable[[ScenProblem], Query]
) -> list[tuple[int, Query]]:
    """Run ``solve(problem) -> record`` in spread order until ``budget`` seconds
    of query time are spent (at least one problem)."""
    out: list[tuple[int, Query]] = []
    spent = 0.0
    for i in spread_order(len(probs)) if budget is not None else range(len(probs)):
        if out and budget is not None and spent >= budget:
            break
        rec = solve(probs[i])
        spent += rec["query_s"]
        out.append((i, rec))
    return sorted(out, key=lambda t: t[0])


def _min_time(fn: Callable[[], _T], repeats: int = FAST_REPEATS) -> tuple[float, _T | None]:
    """(fastest of ``repeats`` calls, last result): for the cheap per-map builds."""
    best, res = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        best = min(best, time.perf_counter() - t0)
    return best, res


def run_ours(algo: str, grid: Grid, probs: list[ScenProblem], repeats: int = FAST_REPEATS) -> Runs:
    """Solve the problems with our grid search, each ``repeats`` times, keeping each problem's fastest time.

    Parameters
    ----------
    algo : str
        ``"astar"`` or ``"dijkstra"``.
    grid : Grid
        The map.
    probs : list of ScenProblem
        The sampled problems.
    repeats : int
        Runs per problem; the minimum time is kept.

    Returns
    -------
    Runs
        The time to load the map into the search buffer, and each problem's record
        (time, expanded cells, length, corner cuts of the path).
    """
    planner = GridSearch(algo)
    load_s = _min_time(lambda: planner.load(grid.state))[0]  # what plan_many does once per map
    pairs = [(p.start, p.goal) for p in probs for _ in range(repeats)]
    res = list(planner.plan_many(grid, pairs))
    out: list[tuple[int, Query]] = []
    for i, _p in enumerate(probs):
        rs = res[i * repeats : (i + 1) * repeats]
        r = rs[0]
        _, cuts = _check_path(grid.state, r.path) if r.found else (None, None)
        out.append(
            (
                i,
                {
                    "query_s": min(x.plan_time_s for x in rs),
                    "expanded": int(r.expanded),
                    "length": r.length if r.found else None,
                    "corner_cuts": cuts,
                    "repeats": repeats,
                },
            )
        )
    return load_s, out


def run_pyastar(grid: Grid, probs: list[ScenProblem], repeats: int = FAST_REPEATS) -> Runs:
    """Solve the problems with pyastar2d (diagonals allowed), each ``repeats`` times, fastest kept.

    Returns
    -------
    Runs
        The time to build its weight array, and each problem's record; the length and
        corner cuts are measured on the path it returns, its own cost kept beside.
    """
    import pyastar2d

    build_s, weights = _min_time(lambda: np.where(grid.state == 0, 1.0, np.inf).astype(np.float32))
    out: list[tuple[int, Query]] = []
    for i, p in enumerate(probs):
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            path = pyastar2d.astar_path(
                weights, (p.start[1], p.start[0]), (p.goal[1], p.goal[0]), allow_diagonal=True
            )
            ts.append(time.perf_counter() - t0)
        xy = None if path is None else np.asarray(path)[:, ::-1]
        length, cuts = _check_path(grid.state, xy)
        out.append(
            (
                i,
                {
                    "query_s": min(ts),
                    "expanded": None,
                    "length": length,
                    "corner_cuts": cuts,
                    "repeats": repeats,
                    "own_cost": None if xy is None else float(len(xy) - 1),
                },
            )
        )
    return build_s, out


def run_astar_side_by_side(
    grid: Grid,
    probs: list[ScenProblem],
    pathfinding_budget: float | None = None,
) -> dict[str, Runs]:
    """Our A* and pyastar2d in alternating rounds: each round runs every
    problem once with one side, then once with the other (ours first in even
    rounds); per problem the fastest of the ``FAST_REPEATS`` rounds is kept.
    A drift of this shared machine's speed then reaches both sides alike
    instead of skewing their ratio.

    With ``pathfinding_budget`` (seconds), each round then runs
    python-pathfinding on its next problems in spread order, until that
    round's share of the budget is spent (one query each, as
    :func:`run_pathfinding`): its queries are then spread over the same
    stretch of time as our rounds, not timed in a phase of their own after
    them (where a slow spell of the machine during our rounds alone would
    skew the ratio).
    """
    runs: dict[str, list[Runs]] = {"dpp-astar": [], "pyastar2d": []}
    if pathfinding_budget is not None:
        pf_build, pf_solve = _pathfinding_solver(grid)
        pf_order = iter(spread_order(len(probs)))
        pf_recs: list[tuple[int, Query]] = []
        spent = 0.0
    for k in range(FAST_REPEATS):
        # who goes first alternates too, so neither side always runs on the other's caches
        for peer in ("dpp-astar", "pyastar2d") if k % 2 == 0 else ("pyastar2d", "dpp-astar"):
            runs[peer].append(
                run_ours("astar", grid, probs, repeats=1)
                if peer == "dpp-astar"
                else run_pyastar(grid, probs, repeats=1)
            )
        if pathfinding_budget is not None:
            share = pathfinding_budget * (k + 1) / FAST_REPEATS
            while spent < share or not pf_recs:
                i = next(pf_order, None)
                if i is None:
                    break
                rec = pf_solve(probs[i])
                spent += rec["query_s"]
                pf_recs.append((i, rec))
    out: dict[str, Runs] = {}
    for peer, rounds in runs.items():
        recs: list[tuple[int, Query]] = []
        for i in range(len(probs)):
            best = min((r[1][i][1] for r in rounds), key=lambda rec: rec["query_s"])
            recs.append((i, {**best, "repeats": FAST_REPEATS}))
        out[peer] = (min(r[0] for r in rounds), recs)
    if pathfinding_budget is not None:
        out["pathfinding-astar"] = (pf_build, sorted(pf_recs, key=lambda t: t[0]))
    return out


def _pathfinding_solver(grid: Grid) -> tuple[float, Callable[[ScenProblem], Query]]:
    """(build_s, solve): python-pathfinding's grid of ``grid`` and a function
    that times one query on it and returns its record."""
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid as PFGrid
    from pathfinding.finder.a_star import AStarFinder

    t0 = time.perf_counter()
    pf = PFGrid(matrix=(grid.state == 0).astype(np.int8))  # > 0: walkable, weight 1
    build_s = time.perf_counter() - t0
    # Its grid is a Python object per cell (a million on 1024x1024), which the
    # collector would soon traverse in full: let it happen now, not inside a timed
    # query (ours or python-pathfinding's).
    gc.collect()
    finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)

    def solve(p: ScenProblem) -> Query:
        t0 = time.perf_counter()
        path, runs = finder.find_path(pf.node(*p.start), pf.node(*p.goal), pf)
        dt = time.perf_counter() - t0
        xy = np.array([(n.x, n.y) for n in path], dtype=np.int64).reshape(-1, 2) if path else None
        length, cuts = _check_path(grid.state, xy)
        return {"query_s": dt, "expanded": int(runs), "length": length, "corner_cuts": cuts, "repeats": 1}

    return build_s, solve


def run_pathfinding(grid: Grid, probs: list[ScenProblem], budget: float | None) -> Runs:
    """Solve the problems with python-pathfinding's A* within a time budget.

    Parameters
    ----------
    grid : Grid
        The map.
    probs : list of ScenProblem
        The sampled problems.
    budget : float or None
        Seconds of query time after which no new problem starts (at least one runs);
        None: every problem.

    Returns
    -------
    Runs
        The time to build the library's graph of the map, and each problem run's index
        and record.
    """
    build_s, solve = _pathfinding_solver(grid)
    return build_s, _budgeted(probs, budget, solve)


def run_scipy(grid: Grid, probs: list[ScenProblem], budget: float | None) -> Runs:
    """Solve the problems with scipy's Dijkstra on the map's sparse graph (distances only, no path) within a
    time budget.

    Parameters
    ----------
    grid : Grid
        The map.
    probs : list of ScenProblem
        The sampled problems.
    budget : float or None
        Seconds of query time after which no new problem starts (at least one runs);
        None: every problem.

    Returns
    -------
    Runs
        The time to build the library's graph of the map, and each problem run's index
        and record.
    """
    from scipy.sparse.csgraph import dijkstra

    build_s, graph = _min_time(lambda: grid_csr(grid.state))
    w = grid.width

    def solve(p: ScenProblem) -> Query:
        t0 = time.perf_counter()
        dist = dijkstra(graph, directed=True, indices=p.start[1] * w + p.start[0])
        dt = time.perf_counter() - t0
        d = float(dist[p.goal[1] * w + p.goal[0]])
        return {
            "query_s": dt,
            "expanded": int(np.count_nonzero(np.isfinite(dist))),
            "length": d if math.isfinite(d) else None,
            "corner_cuts": None,
            "repeats": 1,
        }

    return build_s, _budgeted(probs, budget, solve)


def build_networkx(grid: Grid) -> tuple[Any, float]:
    """The map as a networkx DiGraph of its moves, and the seconds that took to build."""
    import networkx as nx

    t0 = time.perf_counter()
    g = nx.from_scipy_sparse_array(grid_csr(grid.state), create_using=nx.DiGraph)
    return g, time.perf_counter() - t0


def run_networkx(
    algo: str, graph: Any, grid: Grid, probs: list[ScenProblem], budget: float | None
) -> list[tuple[int, Query]]:
    """Solve the problems with networkx's A* (octile heuristic) or Dijkstra within a time budget.

    Parameters
    ----------
    algo : str
        ``"astar"``, else Dijkstra.
    graph : networkx.DiGraph
        The map's graph from :func:`build_networkx`.
    grid : Grid
        The map.
    probs : list of ScenProblem
        The sampled problems.
    budget : float or None
        Seconds of query time after which no new problem starts; None: every problem.

    Returns
    -------
    list of (int, Query)
        Each problem run's index and record.
    """
    import networkx as nx

    w = grid.width

    def octile(a: int, b: int) -> float:
        dx, dy = abs(a % w - b % w), abs(a // w - b // w)
        return max(dx, dy) + (SQRT2 - 1) * min(dx, dy)

    def solve(p: ScenProblem) -> Query:
        s, t = p.start[1] * w + p.start[0], p.goal[1] * w + p.goal[0]
        t0 = time.perf_counter()
        try:
            if algo == "astar":
                path = nx.astar_path(graph, s, t, heuristic=octile, weight="weight")
            else:
                path = nx.dijkstra_path(graph, s, t, weight="weight")
        except nx.NetworkXNoPath:
            path = None
        dt = time.perf_counter() - t0
        xy = None if path is None else np.array([(v % w, v // w) for v in path], dtype=np.int64)
        length, cuts = _check_path(grid.state, xy)
        return {"query_s": dt, "expanded": None, "length": length, "corner_cuts": cuts, "repeats": 1}

    return _budgeted(probs, budget, solve)


# -- the suite --------------------------------------------------------------------------
def run(ctx: BenchContext) -> SuiteResult:
    """Run our A* and Dijkstra and the installed peer libraries on the Moving AI maps' sampled problems.

    Without the data folder, or with no map and scenario in it, the suite is skipped and says why; peers whose
    library is missing are named and left out.

    Parameters
    ----------
    ctx : BenchContext
        ``--quick``, the output folder, workers and progress bars.

    Returns
    -------
    SuiteResult
        The rows, the Markdown table, the targets and the plots.
    """
    out = ctx.out
    root = movingai_dir()
    if root is None:
        why = f"skipped: data not found (the Moving AI folder: {movingai_missing()})"
        print(f"known: {why}", file=out)
        return SuiteResult(SUITE, [], why, extra={"skipped": "data not found"})
    from ..world.io import load_map
    from ..world.movingai import read_scen

    cases = discover_maps(root)
    if ctx.quick:
        cases = quick_maps(cases)
    if not cases:
        print(f"known: skipped: data not found (no .map with a .scen under {root}; {GET_DATA})", file=out)
        return SuiteResult(SUITE, [], "skipped: data not found", extra={"skipped": "no maps"})
    n_problems = N_PROBLEMS_QUICK if ctx.quick else N_PROBLEMS
    wanted = FAST_PEERS if ctx.quick else PEERS
    libs = {
        "pyastar2d": "pyastar2d",
        "pathfinding-astar": "pathfinding",
        "scipy-dijkstra": "scipy",
        "networkx-astar": "networkx",
        "networkx-dijkstra": "networkx",
    }
    missing = sorted({libs[p] for p in wanted if p in libs and not available(libs[p])})
    peers = [p for p in wanted if p not in libs or libs[p] not in missing]

    warm_up()
    _warm_peers(peers)
    rows: list[Row] = []
    disable = ctx.tqdm_disable
    bar = tqdm(cases, desc="known maps", unit="map", file=sys.stderr, disable=disable, leave=False)
    for case in bar:
        bar.set_postfix_str(case.name)
        grid = load_map(case.map_path)
        probs = sample_problems(read_scen(case.scen_path), n_problems)
        base = {
            "suite": SUITE,
            "map": case.name,
            "family": case.family,
            "map_file": case.map_path.name,
            "scen_file": case.scen_path.name,
            "width": case.width,
            "height": case.height,
            "cells": case.cells,
            "free_cells": int(np.count_nonzero(grid.state == 0)),
            "problems_sampled": len(probs),
            "quick": bool(ctx.quick),
        }
        nx_graph: Any = None  # a networkx.DiGraph, built once per map when a networkx peer runs
        nx_build = 0.0  # its build time, read only once it is built
        # python-pathfinding's queries run within our A*'s rounds (see
        # run_astar_side_by_side); on their own only if pyastar2d is missing
        pf_budget = None if ctx.quick or "pathfinding-astar" not in peers else BUDGETS_S["pathfinding-astar"]
        pair = (
            run_astar_side_by_side(grid, probs, pf_budget) if {"dpp-astar", "pyastar2d"} <= set(peers) else {}
        )
        for peer in peers:
            budget = None if ctx.quick else BUDGETS_S.get(peer)
            build_in_time = peer == "scipy-dijkstra"
            if peer in pair:
                build_s, recs = pair[peer]
            elif peer in ("dpp-astar", "dpp-dijkstra"):
                build_s, recs = run_ours(ALGO[peer], grid, probs)
            elif peer == "pyastar2d":
                build_s, recs = run_pyastar(grid, probs)
            elif peer == "pathfinding-astar":
                build_s, recs = run_pathfinding(grid, probs, budget)
            elif peer == "scipy-dijkstra":
                build_s, recs = run_scipy(grid, probs, budget)
            else:
                if case.cells > NX_MAX_CELLS:
                    continue
                if nx_graph is None:
                    nx_graph, nx_build = build_networkx(grid)
                build_s = nx_build
                sub = probs[:: max(1, math.ceil(len(probs) / NX_MAX_PROBLEMS))]
                if probs[-1] not in sub:
                    sub = [*sub[: NX_MAX_PROBLEMS - 1], probs[-1]]
                keep = {id(p): i for i, p in enumerate(probs)}
                recs = [
                    (keep[id(sub[j])], r) for j, r in run_networkx(ALGO[peer], nx_graph, grid, sub, budget)
                ]
            ran = len(recs)
            for i, rec in recs:
                p = probs[i]
                length = rec["length"]
                diff = None if length is None else float(length - p.optimal)
                rows.append(
                    {
                        **base,
                        "peer": peer,
                        "algo": ALGO[peer],
                        "problem": p.index,
                        "scen_line": p.line,
                        "bucket": p.bucket,
                        "start_x": p.start[0],
                        "start_y": p.start[1],
                        "goal_x": p.goal[0],
                        "goal_y": p.goal[1],
                        "optimal_length": p.optimal,
                        "length": length,
                        "length_diff": diff,
                        "is_optimal": diff is not None and abs(diff) <= TOLERANCE,
                        "corner_cuts": rec["corner_cuts"],
                        "own_cost": rec.get("own_cost"),
                        "expanded": rec["expanded"],
                        "query_s": rec["query_s"],
                        "build_s": build_s,
                        "build_in_time": build_in_time,
                        "time_s": rec["query_s"] + (build_s if build_in_time else 0.0),
                        "repeats": rec["repeats"],
                        "budget_s": budget,
                        "ran": ran,
                    }
                )
        del nx_graph
    bar.close()

    summary = summarise(rows)
    ratios = compare(summary)
    targets = make_targets(summary, ratios)
    table = make_table(summary, ratios, ctx.quick, missing)
    plots = _plots(ctx, summary)
    extra = {
        "summary": summary,
        "ratios": ratios,
        "maps": [c.name for c in cases],
        "problems_per_map": n_problems,
        "peers": peers,
        "missing_libraries": missing,
        "budgets_s": None if ctx.quick else BUDGETS_S,
        "fast_repeats": FAST_REPEATS,
        "networkx_limits": {"max_cells": NX_MAX_CELLS, "max_problems": NX_MAX_PROBLEMS},
        "tolerance": TOLERANCE,
    }
    return SuiteResult(SUITE, rows, table, targets, plots, extra)


def _warm_peers(peers: Sequence[str]) -> None:
    """Load each library's code once on a tiny map, so no import or first-call
    cost lands in a timed query."""
    g = Grid(np.zeros((4, 5), dtype=np.uint8))
    probs = [ScenProblem(0, 0, "", 5, 4, (0, 0), (4, 3), 0.0)]
    if "pyastar2d" in peers:
        run_pyastar(g, probs)
    if "pathfinding-astar" in peers:
        run_pathfinding(g, probs, None)
    if "scipy-dijkstra" in peers:
        run_scipy(g, probs, None)
    if "networkx-astar" in peers:
        graph, _ = build_networkx(g)
        run_networkx("astar", graph, g, probs, None)
        run_networkx("dijkstra", graph, g, probs, None)


# -- summaries, targets, table, plot ------------------------------------------------------
def summarise(rows: list[Row]) -> Summary:
    """{map: {"size", "cells", "n", peer: {...}}}."""
    out: Summary = {}
    for r in rows:
        m = out.setdefault(
            r["map"],
            {
                "size": f"{r['width']}x{r['height']}",
                "cells": r["cells"],
                "n": r["problems_sampled"],
                "peers": {},
            },
        )
        m["peers"].setdefault(r["peer"], []).append(r)
    for m in out.values():
        for peer, rs in list(m["peers"].items()):
            q = np.array([r["query_s"] for r in rs])
            t = np.array([r["time_s"] for r in rs])
            exp = [r["expanded"] for r in rs]
            has_exp = all(e is not None for e in exp)
            diffs = [abs(r["length_diff"]) for r in rs if r["length_diff"] is not None]
            m["peers"][peer] = {
                "ran": len(rs),
                "problems": [r["problem"] for r in rs],
                "median_time_s": float(np.median(t)),
                "median_query_s": float(np.median(q)),
                "build_s": float(rs[0]["build_s"]),
                "cells_per_s": float(sum(exp) / q.sum()) if has_exp and q.sum() > 0 else None,
                "optimal": int(sum(r["is_optimal"] for r in rs)),
                "cutting_corners": int(sum((r["corner_cuts"] or 0) > 0 for r in rs)),
                "max_abs_diff": float(max(diffs)) if diffs else None,
                "time_by_problem": {r["problem"]: r["time_s"] for r in rs},
            }
    return out


def _matched_ratio(a: dict[str, Any], b: dict[str, Any]) -> tuple[float | None, int]:
    """median(a) / median(b) over the problems both ran."""
    common = sorted(set(a["time_by_problem"]) & set(b["time_by_problem"]))
    if not common:
        return None, 0
    ta = np.median([a["time_by_problem"][k] for k in common])
    tb = np.median([b["time_by_problem"][k] for k in common])
    return float(ta / tb), len(common)


def compare(summary: Summary) -> Ratios:
    """The ratios the targets judge, per map: our A* over pyastar2d, python-pathfinding over our A*, our
    Dijkstra with its load over scipy's."""
    out: Ratios = {}
    for name, m in summary.items():
        p = m["peers"]
        r: dict[str, float | None] = {}
        if "dpp-astar" in p and "pyastar2d" in p:
            r["astar_over_pyastar"], _ = _matched_ratio(p["dpp-astar"], p["pyastar2d"])
            longest = max(
                p["dpp-astar"]["time_by_problem"], key=lambda k: p["dpp-astar"]["time_by_problem"][k]
            )
            r["astar_over_pyastar_slowest_problem"] = float(
                p["dpp-astar"]["time_by_problem"][longest] / p["pyastar2d"]["time_by_problem"][longest]
            )
        if "dpp-astar" in p and "pathfinding-astar" in p:
            r["pathfinding_over_astar"], r["pathfinding_matched"] = _matched_ratio(
                p["pathfinding-astar"], p["dpp-astar"]
            )
        if "dpp-dijkstra" in p and "scipy-dijkstra" in p:
            ours = p["dpp-dijkstra"]
            with_load = {
                "time_by_problem": {k: v + ours["build_s"] for k, v in ours["time_by_problem"].items()}
            }
            r["dijkstra_over_scipy"], r["scipy_matched"] = _matched_ratio(with_load, p["scipy-dijkstra"])
        out[name] = r
    return out


def make_targets(summary: Summary, ratios: Ratios) -> list[Target]:
    """The suite's targets: our A* against pyastar2d on the large maps, and its speed-up over
    python-pathfinding.

    Parameters
    ----------
    summary : Summary
        Each map's figures per peer.
    ratios : Ratios
        Each map's ratios from :func:`compare`.
    """
    targets = []
    for name, m in summary.items():
        q = ratios[name].get("astar_over_pyastar")
        if m["size"] in ("512x512", "1024x1024") and q is not None:
            targets.append(
                Target(
                    f"our A* median <= pyastar2d's on {name} ({m['size']})",
                    q <= PYASTAR_TARGET_RATIO,
                    f"ratio {q:.2f}",
                    f"slowest problem: {ratios[name]['astar_over_pyastar_slowest_problem']:.2f}; "
                    f"pyastar2d optimal on {m['peers']['pyastar2d']['optimal']}/{m['n']}",
                )
            )
    # python-pathfinding: judged on the same 512x512 and 1024x1024 problems as
    # pyastar2d; every map's figure is given beside it, since on tiny maps a
    # query is a few microseconds, mostly the Python call itself.
    pf = {k: q for k, v in ratios.items() if (q := v.get("pathfinding_over_astar")) is not None}
    big = {k: q for k, q in pf.items() if summary[k]["size"] in ("512x512", "1024x1024")}
    if big:
        worst = min(big, key=big.__getitem__)
        every = min(pf, key=pf.__getitem__)
        targets.append(
            Target(
                f"our A* >= {PATHFINDING_TARGET_SPEEDUP:g}x faster than python-pathfinding "
                f"on the 512x512 and 1024x1024 maps (median over the problems both ran)",
                big[worst] >= PATHFINDING_TARGET_SPEEDUP,
                f"worst {big[worst]:.0f}x on {worst}",
                f"median over those {len(big)} maps {np.median(list(big.values())):.0f}x; "
                f"all {len(pf)} maps: median {np.median(list(pf.values())):.0f}x, "
                f"worst {pf[every]:.0f}x on {every}, best {max(pf.values()):.0f}x",
            )
        )
    sc = {k: q for k, v in ratios.items() if (q := v.get("dijkstra_over_scipy")) is not None}
    if sc:
        worst = max(sc, key=sc.__getitem__)
        targets.append(
            Target(
                "our Dijkstra faster than scipy.sparse.csgraph.dijkstra incl. graph "
                "build (every map; ours incl. its map load)",
                sc[worst] < 1.0,
                f"worst ratio {sc[worst]:.3f} on {worst}",
                f"median ratio over {len(sc)} maps {np.median(list(sc.values())):.3f}",
            )
        )
    return targets


def make_table(summary: Summary, ratios: Ratios, quick: bool, missing: list[str]) -> str:
    """The suite's Markdown table: each peer's median query time per map, and the ratios.

    Parameters
    ----------
    summary : Summary
        Each map's figures per peer.
    ratios : Ratios
        Each map's ratios from :func:`compare`.
    quick : bool
        Whether the run was ``--quick`` (said in the notes).
    missing : list of str
        Peer libraries that are not installed, named in a note.
    """

    def peer(m: dict[str, Any], name: str) -> dict[str, Any] | None:
        p: dict[str, Any] | None = m["peers"].get(name)
        return p

    def ran(m: dict[str, Any], name: str) -> str:
        p = peer(m, name)
        return "" if p is None or p["ran"] == m["n"] else f" [{p['ran']}/{m['n']}]"

    def ratio(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    head = [
        "map",
        "size",
        "n",
        "A*",
        "Dijkstra",
        "pyastar2d",
        "A*/pyastar2d",
        "pathfinding",
        "pathfinding/A*",
        "scipy query",
        "scipy query+build",
        "Dijkstra/scipy",
        "networkx A*",
        "networkx Dijkstra",
    ]
    body: list[list[object]] = []
    for name, m in summary.items():
        r = ratios[name]
        cell: dict[str, str] = {}
        for k in PEERS:
            p = peer(m, k)
            cell[k] = "-" if p is None else fmt_ms(p["median_time_s"]) + ran(m, k)
        sp = peer(m, "scipy-dijkstra")
        body.append(
            [
                name,
                m["size"],
                m["n"],
                cell["dpp-astar"],
                cell["dpp-dijkstra"],
                cell["pyastar2d"],
                ratio(r.get("astar_over_pyastar"), ".2f"),
                cell["pathfinding-astar"],
                ratio(r.get("pathfinding_over_astar"), ".0f"),
                "-" if sp is None else fmt_ms(sp["median_query_s"]) + ran(m, "scipy-dijkstra"),
                cell["scipy-dijkstra"],
                ratio(r.get("dijkstra_over_scipy"), ".3f"),
                cell["networkx-astar"],
                cell["networkx-dijkstra"],
            ]
        )
    t1 = markdown_table(head, body)

    def rate(m: dict[str, Any], k: str) -> str:
        p = peer(m, k)
        if p is None:
            return "-"
        return "n/a" if p["cells_per_s"] is None else f"{p['cells_per_s']:.3g}"

    def opt(m: dict[str, Any], k: str) -> str:
        p = peer(m, k)
        if p is None:
            return "-"
        s = f"{p['optimal']}/{p['ran']}"
        return s + (f" ({p['cutting_corners']} cut corners)" if p["cutting_corners"] else "")

    head2 = [
        "map",
        "A* cells/s",
        "Dijkstra cells/s",
        "pathfinding cells/s",
        "scipy cells/s",
        "optimal: A*",
        "Dijkstra",
        "pyastar2d",
        "pathfinding",
        "scipy",
        "networkx A*",
        "networkx Dijkstra",
    ]
    body2 = [
        [
            name,
            rate(m, "dpp-astar"),
            rate(m, "dpp-dijkstra"),
            rate(m, "pathfinding-astar"),
            rate(m, "scipy-dijkstra"),
            opt(m, "dpp-astar"),
            opt(m, "dpp-dijkstra"),
            opt(m, "pyastar2d"),
            opt(m, "pathfinding-astar"),
            opt(m, "scipy-dijkstra"),
            opt(m, "networkx-astar"),
            opt(m, "networkx-dijkstra"),
        ]
        for name, m in summary.items()
    ]
    t2 = markdown_table(head2, body2)
    notes = [
        "Median time per problem, ms ([ran/n]: a per-map time budget stopped the peer early).",
        (
            "A*/pyastar2d, Dijkstra/scipy: our median over theirs (< 1: ours faster); pathfinding/A*: "
            "speed-up of our A* over python-pathfinding on the problems both ran."
        ),
        (
            f"Ours and pyastar2d: each problem timed {FAST_REPEATS} times, minimum kept (our A* and "
            f"pyastar2d in alternating rounds over the map's problems, side by side); the others once "
            f"(cheap per-map builds - our map copy, pyastar2d's weights, scipy's CSR graph - also the "
            f"fastest of {FAST_REPEATS}). python-pathfinding runs after each of those rounds with "
            f"1/{FAST_REPEATS} of its budget, so that its queries and our rounds share the same "
            "stretch of time. "
            "Ours: search only, the map copied once per map (Dijkstra/scipy adds that copy to ours). "
            "pyastar2d: one astar_path call (its wrapper copies and scans the weight array each call). "
            "scipy: settles every reachable cell (no target exit); query+build charges the CSR "
            "build to each problem."
        ),
        (
            "pyastar2d charges diagonal steps 1 and cuts corners: its octile path lengths are "
            "compared with the optimum as they are. cells/s: expansions (scipy: settled cells) per "
            "second of query time; n/a where the library gives no count."
        ),
    ]
    if quick:
        notes.append("--quick: 2 maps, 3 problems, fast peers only (no python-pathfinding, no networkx).")
    else:
        notes.append(
            "Budgets per map (s of query time): "
            + ", ".join(f"{k} {v:g}" for k, v in BUDGETS_S.items())
            + f"; networkx only on maps <= {NX_MAX_CELLS:,} cells, <= {NX_MAX_PROBLEMS} problems."
        )
    if missing:
        notes.append(
            f"Not installed, not run: {', '.join(missing)} (the bench extra: {install_hint('bench')})."
        )
    return t1 + "\n\n" + t2 + "\n\n" + "\n".join(f"* {n}" for n in notes)


def _plots(ctx: BenchContext, summary: Summary) -> list[Path]:
    if not summary:
        return []
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(summary)  # already sorted by cells
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(7, 0.55 * len(names) + 3), 5))
    markers = dict(zip(PEERS, "os^vDPX"))
    for peer in PEERS:
        ys = [summary[n]["peers"].get(peer, {}).get("median_time_s") for n in names]
        if all(y is None for y in ys):
            continue
        xs = [xi for xi, y in zip(x, ys) if y is not None]
        label = peer + (" (query+build)" if peer == "scipy-dijkstra" else "")
        ax.plot(xs, [y * 1e3 for y in ys if y is not None], marker=markers[peer], ls="-", lw=0.8, label=label)
    ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels([f"{n}\n{summary[n]['size']}" for n in names], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("median time per problem (ms, log)")
    ax.set_title("Known-map search on Moving AI maps (maps ordered by cell count)")
    ax.grid(True, which="both", axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "known-median-time.png"
    save_figure(fig, path, "dpp bench", dpi=110)
    plt.close(fig)
    return [path]
