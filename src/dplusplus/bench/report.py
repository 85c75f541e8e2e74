"""What every benchmark suite hands back, and how it is written and printed.

A suite is a module of :mod:`dplusplus.bench` with a function
``run(ctx: BenchContext) -> SuiteResult``.  Rows are plain dicts, one per
measurement, carrying their exact parameters and the package version, so the
files of two machines can be merged and compared.  Each suite writes, into the
output folder: ``<suite>.json`` (everything), ``<suite>.csv`` (the rows),
``<suite>.md`` (the summary table) and its PNG plots.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from ..outputs import write_text
from .common import machine

#: One measurement: its parameters and figures, JSON values (a CSV line, a JSON object).
Row = dict[str, Any]


@dataclass
class BenchContext:
    """Settings shared by all suites."""

    quick: bool = False
    out_dir: Path = Path("bench-results")
    workers: int | None = None  # local processes for sweeps (None: all cores)
    scheduler: str | None = None  # dask.distributed scheduler address, e.g. tcp://127.0.0.1:8786
    progress: bool | None = None  # tqdm's "None": bars only on a terminal
    sample_seed: int | None = None  # unknown: the problem sample's seed (None: the suite's own)
    out: TextIO = field(default_factory=lambda: sys.stdout)  # looked up when made, not at import

    @property
    def tqdm_disable(self) -> bool | None:
        """tqdm's ``disable`` for this run's :attr:`progress` (None: bars only on a terminal)."""
        return tqdm_disable(self.progress)


def tqdm_disable(progress: bool | None) -> bool | None:
    """tqdm's ``disable`` for a ``progress`` setting: None means bars only on a terminal."""
    return None if progress is None else not progress


@dataclass
class Target:
    """A figure a suite promises, and whether this run met it.

    Attributes
    ----------
    name : str
        What is promised, in words.
    passed : bool
        Whether the run met it.
    value : str
        The measured value as shown.
    note : str
        What goes with the value (the figures it comes from).
    """

    name: str
    passed: bool
    value: str
    note: str = ""


@dataclass
class SuiteResult:
    """What one suite returns: its rows and table, targets, plots and JSON extras.

    Attributes
    ----------
    suite : str
        The suite's name.
    rows : list of Row
        The measured rows (the CSV and JSON).
    table : str
        The Markdown table.
    targets : list of Target
        The targets, passed or not.
    plots : list of Path
        The pictures written.
    extra : dict
        More JSON-ready figures for the suite's JSON file.
    """

    suite: str
    rows: list[Row]
    table: str  # Markdown
    targets: list[Target] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)  # JSON


def failed_targets(targets: list[Target]) -> list[Target]:
    """The targets that were missed."""
    return [t for t in targets if not t.passed]


def fmt_ms(seconds: float | None) -> str:
    """Seconds as milliseconds for a table: 3 significant digits, thousands grouped."""
    if seconds is None:
        return "-"
    v = seconds * 1e3
    return f"{v:.3g}" if v < 1000 else f"{v:,.0f}"


def markdown_table(headers: list[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def write(result: SuiteResult, ctx: BenchContext) -> list[Path]:
    """Write JSON, CSV and Markdown; print the table and the targets."""
    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = machine()
    rows = [{**r, "version": meta["version"]} for r in result.rows]
    paths = []
    p = out / f"{result.suite}.json"
    write_text(
        p,
        json.dumps(
            {
                "suite": result.suite,
                "quick": ctx.quick,
                "machine": meta,
                "rows": rows,
                "targets": [t.__dict__ for t in result.targets],
                "extra": result.extra,
            },
            indent=1,
            default=str,
        ),
        "dpp bench",
    )
    paths.append(p)
    if rows:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        p = out / f"{result.suite}.csv"
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
        write_text(p, buf.getvalue(), "dpp bench")
        paths.append(p)
    md = [f"## {result.suite}", "", result.table, ""]
    if result.targets:
        md += ["| target | result | value |", "|---|---|---|"]
        md += [
            f"| {t.name} | {'PASS' if t.passed else 'FAIL'} | {t.value}"
            f"{' (' + t.note + ')' if t.note else ''} |"
            for t in result.targets
        ]
    md += [""] + [f"![{p.stem}]({p.name})" for p in result.plots]
    p = out / f"{result.suite}.md"
    write_text(p, "\n".join(md) + "\n", "dpp bench")
    paths.append(p)
    print(f"\n== {result.suite} ==\n{result.table}", file=ctx.out)
    for t in result.targets:
        print(
            f"  [{'PASS' if t.passed else 'FAIL'}] {t.name}: {t.value}"
            f"{' (' + t.note + ')' if t.note else ''}",
            file=ctx.out,
        )
    print(f"  written: {', '.join(str(x) for x in paths + result.plots)}", file=ctx.out)
    return paths
