"""``dpp bench``: the speed benchmarks, printed side by side."""

from __future__ import annotations

import gc
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..extras import MissingExtraError, require
from .app import EXIT_OK, EXIT_TARGET_FAILED
from .args import DEFAULTS, BadInput, Subparsers, int_at_least, shown
from .options import FORMATTER

if TYPE_CHECKING:
    import argparse

    from ..bench.report import SuiteResult, Target

BENCH_SUITES = ("core", "known", "cycle", "growth", "unknown", "startup", "physics", "robust")
#: What a suite needs beyond the base install: the extra and its packages.  A suite named
#: on the command line without them is refused (exit 2); ``all`` leaves it out, saying so.
#: ``robust`` needs none: its MuJoCo and simavr rows are left out, with a note, without them.
BENCH_NEEDS = {
    "known": ("bench", ("pyastar2d", "pathfinding", "scipy", "networkx")),
    "physics": ("physics", ("mujoco",)),
}
BENCH_EXIT_CODES = """exit codes:
  0 every suite met its targets (a suite without its data is skipped, not failed)
  1 a suite missed a target (the misses are named in one line on stderr)
  2 bad input (one line on stderr)
  70 internal error, a bug (one line; DPP_DEBUG=1 shows the traceback)

Moving AI data (suites known, unknown, robust's crops; core's known-map part): --data DIR or
$DPP_MOVINGAI; to get it: scripts/get-movingai.sh, docs/benchmarks.md."""


def add_parser(sub: Subparsers) -> None:
    """Add the ``bench`` command and its options to the ``dpp`` parser.

    Parameters
    ----------
    sub : Subparsers
        The ``dpp`` parser's subcommands; the new parser's ``func`` is :func:`run`.
    """
    sp = sub.add_parser(
        "bench",
        help="speed benchmarks, printed side by side",
        formatter_class=FORMATTER,
        epilog=BENCH_EXIT_CODES,
    )
    sp.add_argument(
        "suites",
        nargs="*",
        metavar="SUITE",
        help="core (default: the core figures), known, cycle, growth, unknown, startup, "
        "physics (the MuJoCo body's real-time factor), robust (the robot under ranger noise), or all",
    )
    sp.add_argument("--quick", action="store_true", help="small sizes, a few seconds")
    sp.add_argument("--json", metavar="FILE", help="core: also write the figures as JSON")
    sp.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help=shown("folder for each suite's JSON, CSV, Markdown and plots (default {bench_out})"),
    )
    sp.add_argument(
        "--data",
        metavar="DIR",
        help="the Moving AI data folder (default: $DPP_MOVINGAI; "
        "to get it: scripts/get-movingai.sh, docs/benchmarks.md)",
    )
    sp.add_argument(
        "--workers",
        type=int_at_least(1),
        metavar="N",
        help="sweeps: local worker processes (default: all cores)",
    )
    sp.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="sweeps: run on this dask.distributed scheduler instead",
    )
    sp.add_argument(
        "--sample-seed",
        type=int_at_least(0),
        metavar="N",
        help="unknown: draw its problem sample with this seed instead of the suite's "
        "(a held-out sample of the same maps)",
    )
    sp.set_defaults(func=run)


def run(a: argparse.Namespace) -> int:
    """Run the benchmark suites named on the command line, each into its files under ``--out``.

    Only ``core`` without ``--out`` prints its figures and writes no folder.  ``all`` runs
    every suite whose extra is installed and names on stderr those it leaves out.

    Parameters
    ----------
    a : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        EXIT_OK when every suite met its targets, EXIT_TARGET_FAILED when one missed.

    Raises
    ------
    InputError
        An unknown suite, a bad ``--scheduler``, ``--data`` or output path.
    MissingExtraError
        A suite named explicitly needs an extra that is not installed.
    """
    import importlib

    from ..bench.report import BenchContext, write

    bad = [x for x in a.suites if x not in (*BENCH_SUITES, "all")]
    if bad:
        raise BadInput(f"bench: unknown suite {bad[0]!r} (choose from {', '.join(BENCH_SUITES)}, all)")
    suites = list(dict.fromkeys(a.suites)) or ["core"]
    if a.scheduler is not None:  # before any suite runs: it would fail only once at its sweep
        from ..bench.sweep import check_scheduler

        check_scheduler(a.scheduler)
    for name in suites:
        if name in BENCH_NEEDS:
            extra, modules = BENCH_NEEDS[name]
            require(extra, f"bench {name}", *modules)
    if a.data is not None:  # every suite, and the sweep's worker processes, read $DPP_MOVINGAI
        from ..bench.common import DATA_ENV, movingai_dir

        os.environ[DATA_ENV] = str(movingai_dir(a.data))
    if "all" in suites:
        # "all" runs the suites whose extras are installed, and names those it leaves out.
        kept = []
        for name in BENCH_SUITES:
            try:
                if name in BENCH_NEEDS:
                    require(BENCH_NEEDS[name][0], f"bench {name}", *BENCH_NEEDS[name][1])
                kept.append(name)
            except MissingExtraError as e:
                print(f"dpp: bench all: left out: {e}", file=sys.stderr)
        suites = kept
    from ..outputs import check_destination, prepare_folder

    targets: dict[str, list[Target]] = {}  # each suite's targets, passed or not
    out = Path(a.out or DEFAULTS["bench_out"])
    if a.json:
        check_destination(a.json, "bench --json", (".json",), kind="the figures are a JSON file")
    if suites == ["core"] and a.out is None:
        from ..bench.core import run_bench

        targets["core"] = run_bench(quick=a.quick, json_path=a.json)
        return _bench_exit(targets)
    prepare_folder(out, "bench --out")
    ctx = BenchContext(
        quick=a.quick, out_dir=out, workers=a.workers, scheduler=a.scheduler, sample_seed=a.sample_seed
    )
    for name in suites:
        if name == "core":
            from ..bench.core import run_bench

            targets[name] = run_bench(quick=a.quick, json_path=str(out / "core.json"))
            continue
        module = importlib.import_module(f"..bench.{name}", __package__)
        # A suite's garbage is not the next one's to collect (docs/performance.md).
        gc.collect()
        result: SuiteResult = module.run(ctx)
        write(result, ctx)
        targets[name] = result.targets
    return _bench_exit(targets)


def _bench_exit(targets: dict[str, list[Target]]) -> int:
    """0 if every suite met its targets; else one line on stderr naming the misses, and
    EXIT_TARGET_FAILED."""
    from ..bench.report import failed_targets

    missed = {suite: failed_targets(ts) for suite, ts in targets.items()}
    counts = [f"{suite} {len(m)} of {len(targets[suite])}" for suite, m in missed.items() if m]
    if not counts:
        return EXIT_OK
    print(f"dpp: bench: targets missed: {', '.join(counts)} (exit {EXIT_TARGET_FAILED})", file=sys.stderr)
    return EXIT_TARGET_FAILED
