"""`dpp bench robust`: the robot half under ranger noise, on the grid body (fast); its
table, its files, and a host that says "reached" where the body is not."""

from __future__ import annotations

import csv
import dataclasses
import json

import pytest

from dplusplus.bench import robust
from dplusplus.bench.report import BenchContext, SuiteResult, write
from dplusplus.cli import main
from dplusplus.navigation.body import BodyReport
from dplusplus.planners.dpp import DPlusPlus
from dplusplus.system.embodied import run_embodied
from helpers import BUNDLED_MOVINGAI

HEADERS = (
    "| body | noise | runs | reached | false reached | collisions | false walls | missed walls "
    "| moves vs clean | time vs clean | max pose error |"
)


@pytest.fixture(scope="module")
def quick_grid(tmp_path_factory) -> tuple[SuiteResult, BenchContext]:
    """The quick suite on the grid body alone, written out once for the module's tests."""
    ctx = BenchContext(quick=True, out_dir=tmp_path_factory.mktemp("robust"), progress=False)
    with pytest.MonkeyPatch.context() as mp:
        # the bundled Moving AI files hold the three maps the crops are cut from
        mp.setenv("DPP_MOVINGAI", str(BUNDLED_MOVINGAI))
        res = robust.run_suite(ctx, bodies=("grid",))
    write(res, ctx)
    return res, ctx


@pytest.mark.slow
def test_the_quick_suite_on_the_grid_body(quick_grid):
    res, _ctx = quick_grid
    assert res.suite == "robust"
    assert res.table.splitlines()[0] == HEADERS
    # the paper's maze and three crops, each at every noise level with the quick seeds
    problems = {r["problem"] for r in res.rows}
    assert len(problems) == 4 and "paper maze 7x6" in problems
    assert len(res.rows) == 4 * len(robust.NOISES) * robust.QUICK_SEEDS
    lines = [ln for ln in res.table.splitlines() if ln.startswith("| grid |")]
    assert [ln.split(" | ")[1] for ln in lines] == list(robust.NOISES)
    noise_free = [r for r in res.rows if r["noise"] == "none"]
    # without noise the evidence is the truth: every run reaches, and the map holds no lie
    assert all(r["reached"] and r["false_walls"] == r["missed_walls"] == 0 for r in noise_free)
    assert all(r["moves_vs_clean"] == 1.0 for r in noise_free)
    by_name = {t.name: t for t in res.targets}
    assert set(by_name) == {
        "no false reached",
        "grid, sharp: 100 % reached",
        "grid, sharp: 0 robot collisions",
        f"grid, sharp:scale=2: >= {robust.TARGET_REACHED_2X_PCT:g} % reached",
    }
    assert by_name["no false reached"].passed, by_name["no false reached"]
    assert by_name["grid, sharp: 100 % reached"].passed and by_name["grid, sharp: 0 robot collisions"].passed


@pytest.mark.slow
def test_the_suite_writes_its_files(quick_grid):
    res, ctx = quick_grid
    data = json.loads((ctx.out_dir / "robust.json").read_text())
    assert data["suite"] == "robust" and len(data["rows"]) == len(res.rows)
    assert [(s["body"], s["noise"]) for s in data["extra"]["summary"]] == [("grid", n) for n in robust.NOISES]
    with (ctx.out_dir / "robust.csv").open() as fh:
        got = list(csv.DictReader(fh))
    assert len(got) == len(res.rows) and {"false_reached", "false_walls", "missed_walls", "true_cell"} <= set(
        got[0]
    )
    md = (ctx.out_dir / "robust.md").read_text()
    assert HEADERS in md and "| target | result | value |" in md


def _false_reached_row() -> dict:
    """A real run on the paper's maze whose body report is swapped for one ending a cell short
    of the goal: the host says reached, the truth says (6, 4)."""
    maze = robust.paper_maze()
    res = run_embodied(maze.grid, maze.start, maze.goal, DPlusPlus(3, connectivity=4), body="grid")
    assert res.status == "reached"
    x_m, y_m = (6 + 0.5) * 0.3, -(4 + 0.5) * 0.3
    fake = dataclasses.replace(res, body=BodyReport(kind="grid", true_trajectory=[[x_m, y_m, -90.0]]))
    return robust.score(maze, "grid", "sharp", 7, robust.outcome_of(fake))


def test_a_false_reached_is_caught():
    row = _false_reached_row()
    assert row["status"] == "reached" and row["true_cell"] == [6, 4]
    assert row["false_reached"] and not row["reached"]
    rows = [row]
    robust.add_clean_ratios(rows)
    summary = robust.summarise(rows)
    assert summary[0]["false_reached"] == 1 and summary[0]["reached"] == 0
    targets = {t.name: t for t in robust.check_targets(rows, summary)}
    miss = targets["no false reached"]
    assert not miss.passed and miss.value == "1 of 1 runs"
    assert "seed 7" in miss.note and "(6, 4)" in miss.note
    assert not targets["grid, sharp: 100 % reached"].passed


def test_dpp_bench_robust_exits_1_naming_the_miss(monkeypatch, tmp_path, capsys):
    row = _false_reached_row()

    def fake_run(ctx: BenchContext) -> SuiteResult:
        rows = [row]
        robust.add_clean_ratios(rows)
        summary = robust.summarise(rows)
        return SuiteResult("robust", rows, robust.table(summary), robust.check_targets(rows, summary))

    monkeypatch.setattr(robust, "run", fake_run)
    assert main(["bench", "robust", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("dpp: bench: targets missed: robust 2 of 3"), err
    assert "| no false reached | FAIL |" in (tmp_path / "robust.md").read_text()


@pytest.mark.parametrize(("noise", "seed"), [("sharp", 2), ("sharp:scale=2", 3), ("sharp:scale=4", 1)])
def test_a_phantom_wall_that_closes_the_paper_maze_is_looked_at_again(noise, seed):
    """On these seeds a spike walls off the one cell that leads on (or the goal) once every
    other cell is known: the host doubts that weak wall before it would end ``unreachable``,
    looks again, and the robot reaches the goal."""
    row = robust.run_in_process(robust.paper_maze(), "grid", noise, seed)
    assert row["status"] == "reached" and row["reached"] and not row["false_reached"], row
