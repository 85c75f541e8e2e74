"""`dpp bench cycle --quick`: the suite runs and writes what it promises."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dplusplus.bench import cycle
from dplusplus.bench.report import BenchContext, write


def test_cycle_suite_quick(tmp_path):
    ctx = BenchContext(quick=True, out_dir=tmp_path, progress=False)
    res = cycle.run(ctx)
    by = {}
    for r in res.rows:
        by.setdefault(r["sweep"], []).append(r)
    assert [r["range"] for r in by["range"]] == list(cycle.R_QUICK)
    assert [r["size"] for r in by["size"]] == list(cycle.SIZES_QUICK)
    assert all(0 < r["median_s"] <= r["p99_s"] for r in by["range"] + by["size"])
    assert all(r["rounds"] == cycle.ROUNDS_QUICK and min(r["round_medians_s"]) == r["median_s"]
               for r in by["range"] + by["size"])
    assert all(100 < r["peak_rss_mb"] < 4096 for r in by["memory"])
    assert {t.name.split(" ")[0] for t in res.targets} == {"D++", "largest", "cycle", "512x512"}
    paths = write(res, ctx)
    data = json.loads((tmp_path / "cycle.json").read_text())
    assert data["suite"] == "cycle" and len(data["rows"]) == len(res.rows)
    assert all(p.exists() for p in paths + res.plots)


def test_rows_report_the_round_with_the_lowest_median():
    slow, fast, mid = np.full(9, 3.0), np.array([1.0] * 8 + [5.0]), np.full(7, 2.0)
    row = cycle._row([slow, fast, mid])
    assert row["median_s"] == 1.0 and row["cycles"] == 9
    assert row["p99_s"] == pytest.approx(np.percentile(fast, 99))
    assert row["rounds"] == 3 and row["round_medians_s"] == [3.0, 1.0, 2.0]
