"""scripts/dppm_samples.py: D++M against D* Lite, problem by problem, over samples."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from dplusplus.bench.sweep import read_rows
from dplusplus.bench.unknown import navigate_task
from helpers import BUNDLED_MOVINGAI, REPO, subprocess_env

SCRIPT = REPO / "scripts" / "dppm_samples.py"


def _run(*argv: str) -> subprocess.CompletedProcess:
    env = dict(subprocess_env(), DPP_MOVINGAI=str(BUNDLED_MOVINGAI))
    return subprocess.run(
        [sys.executable, str(SCRIPT), *argv],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        check=False,
    )


def test_each_problem_is_run_by_both_planners_and_the_paired_mean_is_theirs(tmp_path, monkeypatch):
    rows_file = tmp_path / "rows.jsonl"
    out = _run("--maps", "maze-32-32-2", "--seeds", "2024,1", "--workers", "1", "--rows", str(rows_file))
    assert out.returncode == 0, out.stderr
    rows = read_rows(rows_file)
    assert len(rows) == 2 * 2 * 12  # two samples of 12 problems, two planners
    dppm, dsl = rows[0::2], rows[1::2]
    for a, b in zip(dppm, dsl):
        assert (a["planner"], b["planner"]) == ("dppm", "dstar-lite")
        assert (a["map"], a["index"], a["seed"]) == (b["map"], b["index"], b["seed"])
    assert {r["seed"] for r in rows} == {2024, 1}
    # The suite's own task function gives D* Lite the same length on the same problem.
    monkeypatch.setenv("DPP_MOVINGAI", str(BUNDLED_MOVINGAI))
    first = dsl[0]
    ref = navigate_task(
        first["map"],
        first["start"],
        first["goal"],
        "dstar-lite",
        10,
        first["max_steps"],
        optimal=first["optimal"],
    )
    assert ref["length_ratio"] == pytest.approx(first["ratio"])
    line = next(x for x in out.stdout.splitlines() if x.startswith("all "))
    runs, mean_a, mean_b, paired, _se, p90_a, _p90_b, largest = line.split()[1:]
    a = np.array([r["ratio"] for r in dppm])
    b = np.array([r["ratio"] for r in dsl])
    assert int(runs) == 24
    assert float(mean_a) == pytest.approx(a.mean(), abs=1e-4)
    assert float(mean_b) == pytest.approx(b.mean(), abs=1e-4)
    assert float(paired) == pytest.approx((a - b).mean(), abs=1e-4)
    assert float(p90_a.split("+-")[0]) == pytest.approx(np.percentile(a, 90), abs=1e-3)
    assert float(largest) == pytest.approx((a / b).max(), abs=1e-3)


def test_a_baseline_runs_on_the_same_problems_in_the_same_run(tmp_path):
    rows_file = tmp_path / "rows.jsonl"
    out = _run(
        "--maps",
        "maze-32-32-2",
        "--seeds",
        "2024",
        "--problems",
        "3",
        "--workers",
        "1",
        "--dppm",
        '{"budget": 64}',
        "--baseline",
        '{"budget": 64}',
        "--rows",
        str(rows_file),
    )
    assert out.returncode == 0, out.stderr
    rows = read_rows(rows_file)
    assert [r["variant"] for r in rows[:3]] == ["dppm", "baseline", "dstar-lite"]
    assert len(rows) == 3 * 3  # three problems, three variants
    for a, b in zip(rows[0::3], rows[1::3]):
        assert (a["map"], a["index"]) == (b["map"], b["index"])
        assert a["ratio"] == b["ratio"]  # the same planner and options: the same run
    assert "dppm against baseline" in out.stdout
    line = next(x for x in out.stdout.splitlines() if x.startswith("all "))  # the first table's
    assert float(line.split()[4]) == 0.0


def test_the_tail_lists_exactly_the_problems_above_the_ratio_with_the_baselines(tmp_path):
    rows_file = tmp_path / "rows.jsonl"
    out = _run(
        "--maps",
        "maze-32-32-2",
        "--seeds",
        "2024",
        "--problems",
        "6",
        "--workers",
        "1",
        "--dppm",
        '{"budget": 16}',
        "--baseline",
        '{"budget": 4000000, "carry": 1}',
        "--tail",
        "2.5",
        "--rows",
        str(rows_file),
    )
    assert out.returncode == 0, out.stderr
    rows = read_rows(rows_file)
    groups = [rows[i : i + 3] for i in range(0, len(rows), 3)]
    above = {g[0]["index"]: g for g in groups if g[0]["ratio"] / g[2]["ratio"] > 2.5}
    lines = [x for x in out.stdout.splitlines() if x.startswith("  mapf/")]
    assert f"tail: {len(above)} of {len(groups)} problems above 2.5x" in out.stdout
    listed = {}
    for x in lines:
        m = re.search(r"#(\d+): dppm ([\d.]+), dstar-lite ([\d.]+) .*baseline ([\d.]+) \(([\d.]+)x, (\w+)", x)
        assert m, x
        listed[int(m[1])] = m
    assert set(listed) == set(above)
    for index, m in listed.items():
        a, b, c = (r["ratio"] for r in above[index])
        assert float(m[2]) == pytest.approx(a, abs=1e-3)
        assert float(m[3]) == pytest.approx(c, abs=1e-3)
        assert float(m[4]) == pytest.approx(b, abs=1e-3)
        assert (m[6] == "within") == (b / c <= 2.5)
    worst = [float(m[2]) / float(m[3]) for m in (listed[int(re.search(r"#(\d+)", x)[1])] for x in lines)]
    assert worst == sorted(worst, reverse=True)


@pytest.mark.parametrize(
    "argv",
    [
        ["--dppm", '{"budget": 2}'],
        ["--dppm", "[1]"],
        ["--dppm", "{"],
        ["--seeds", "1,x"],
        ["--maps", "nowhere"],
        ["--workers", "0"],
        ["--problems", "0"],
        ["--suite", "nowhere"],
        ["--baseline", "{"],
        ["--tail", "0"],
        ["--tail", "x"],
    ],
)
def test_bad_options_are_one_line_and_exit_2(argv):
    out = _run(*argv)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert re.search(r"error: .+", out.stderr.strip().splitlines()[-1])
