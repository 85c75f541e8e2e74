"""The ``dpp`` command line: names, JSON shapes and exit codes are a contract."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dplusplus.cli import main
from helpers import BUNDLED_MOVINGAI, NAV_FIELDS

ARENA = BUNDLED_MOVINGAI / "dao" / "arena.map"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _txt(tmp_path: Path, rows: list[str]) -> str:
    p = tmp_path / "m.txt"
    p.write_text("\n".join(rows) + "\n")
    return str(p)


def test_plan_json_contract(capsys):
    code, out, _ = run(capsys, "plan", str(ARENA), "--start", "3,3", "--goal", "40,40", "--json")
    assert code == 0
    j = json.loads(out)
    assert set(j) == {"status", "algo", "start", "goal", "path", "length", "expanded", "plan_time_s"}
    assert j["status"] == "found" and j["algo"] == "astar"
    assert j["path"][0] == [3, 3] and j["path"][-1] == [40, 40]


def test_plan_unreachable_exit_3(capsys, tmp_path):
    m = _txt(tmp_path, ["..#..", "..#..", "..#.."])
    code, out, _ = run(capsys, "plan", m, "--start", "0,0", "--goal", "4,2", "--json", "--algo", "dijkstra")
    assert code == 3 and json.loads(out)["status"] == "unreachable"
    assert json.loads(out)["length"] is None


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "missing.map", "--start", "0,0", "--goal", "1,1"], "missing.map"),
        (["plan", "{m}", "--start", "0,0", "--goal", "9,9"], "outside"),
        (["plan", "{m}", "--start", "2,0", "--goal", "0,0"], "blocked"),
        (["plan", "{m}", "--start", "a,b", "--goal", "0,0"], "X,Y"),
        (["plan", "{m}", "--start", "0,0"], "--goal"),
        (["navigate", "{m}", "--start", "0,0", "--goal", "4,0", "--range", "0"], ">= 1"),
        (["navigate", "{m}", "--start", "0,0", "--goal", "4,0", "--cycle-ms", "-3"], ">= 0"),
        (["navigate", "{m}", "--start", "0,0", "--goal", "4,0", "--algo", "magic"], "invalid choice"),
        (["scen", "{m}"], "version"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, argv, needle):
    m = _txt(tmp_path, ["..#..", ".....", "....."])
    code, _out, err = run(capsys, *[a.replace("{m}", m) for a in argv])
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("dpp: error:") and needle in err
    assert "Traceback" not in err


def test_scen_full_file_and_json(capsys, movingai):
    scen = movingai / "dao" / "arena.map.scen"
    code, out, _ = run(capsys, "scen", str(scen))
    assert code == 0 and "160 of 160 problems, 160 match" in out
    code, out, err = run(capsys, "scen", str(scen), "--limit", "7", "--json", "--algo", "dijkstra")
    rows = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and len(rows) == 7 and rows[-1]["index"] == 159
    assert all({"index", "optimal", "status", "length"} <= set(r) for r in rows)
    assert "7 of 160 problems" in err


def test_scen_mismatch_exit_1(capsys, movingai, tmp_path):
    src = movingai / "dao" / "arena.map.scen"
    lines = src.read_text().splitlines()
    fields = lines[5].split("\t")
    fields[-1] = str(float(fields[-1]) + 1.0)  # a wrong optimal length
    lines[5] = "\t".join(fields)
    (tmp_path / "arena.map").write_bytes((movingai / "dao" / "arena.map").read_bytes())
    bad = tmp_path / "arena.map.scen"
    bad.write_text("\n".join(lines) + "\n")
    code, out, _ = run(capsys, "scen", str(bad))
    assert code == 1 and "mismatch: problem 4 (line 6)" in out and "1 mismatch" in out


def test_the_command_line_s_wait_defaults_are_the_loop_s():
    # the parser's table stays light at import, so it spells the loop's defaults out again
    from dplusplus.cli.args import DEFAULTS
    from dplusplus.navigation.loop import DEFAULT_GIVE_WAY, DEFAULT_PATIENCE

    assert (DEFAULTS["give_way"], DEFAULTS["patience"]) == (DEFAULT_GIVE_WAY, DEFAULT_PATIENCE)


def test_navigate_json_png_and_exit_codes(capsys, tmp_path):
    m = _txt(tmp_path, ["........", "..####..", "........", "........"])
    png = tmp_path / "run.png"
    code, out, _ = run(
        capsys, "navigate", m, "--start", "0,3", "--goal", "7,0", "--range", "2", "--json", "--png", str(png)
    )
    j = json.loads(out)
    assert code == 0 and j["status"] == "reached" and j["algo"] == "dpp"
    assert set(j) == NAV_FIELDS
    assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG"
    code, out, _ = run(
        capsys,
        "navigate",
        m,
        "--start",
        "0,3",
        "--goal",
        "7,0",
        "--algo",
        "astar-replan",
        "--max-steps",
        "3",
        "--json",
    )
    assert code == 4 and json.loads(out)["status"] == "step_limit"
    w = _txt(tmp_path, ["..#..", "..#..", "..#.."])
    code, out, _ = run(capsys, "navigate", w, "--start", "0,0", "--goal", "4,0", "--json")
    assert code == 3 and json.loads(out)["status"] == "unreachable"


def test_demo_writes_pictures(capsys, tmp_path):
    code, out, _ = run(capsys, "demo", "--out", str(tmp_path / "d"))
    assert code == 0
    for name in ("u-trap", "maze", "open-field"):
        assert name in out
        assert (tmp_path / "d" / f"{name}.png").stat().st_size > 1000
    assert str(tmp_path / "d") in out


def _bench_ran(code: int, err: str) -> None:
    """A bench run ended well: 0, or 1 with the targets it missed (speed, which a loaded
    machine may miss, is for `dpp bench` to judge, not for the tests)."""
    assert code == 0 or (code == 1 and "dpp: bench: targets missed: core" in err), err


def test_bench_quick_prints_the_side_by_side_table(capsys, tmp_path):
    code, out, err = run(capsys, "bench", "--quick", "--json", str(tmp_path / "b.json"))
    _bench_ran(code, err)
    assert "D++ cycle time" in out and "Targets" in out
    report = json.loads((tmp_path / "b.json").read_text())
    assert {r["range"] for r in report["dpp"]} == {5, 15, 50}
    assert all(r["median_s"] > 0 for r in report["dpp"])


def test_bench_core_out_makes_the_directory(capsys, tmp_path):
    out_dir = tmp_path / "not" / "yet"
    code, _out, err = run(capsys, "bench", "--quick", "--out", str(out_dir))
    _bench_ran(code, err)
    report = json.loads((out_dir / "core.json").read_text())
    assert {r["range"] for r in report["dpp"]} == {5, 15, 50}


def test_entry_point_runs_as_a_program():
    p = subprocess.run(
        [sys.executable, "-m", "dplusplus.cli", "plan", str(ARENA), "--start", "3,3", "--goal", "4,4"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 0 and "found, length 1.41421" in p.stdout


def test_version_prints_the_installed_version_and_exits_0():
    """``dpp --version`` prints the version ``dplusplus.__version__`` reads (one line on stdout,
    nothing on stderr, exit 0) and ``dpp --help`` lists the option."""
    import dplusplus
    from helpers import run_dpp

    p = run_dpp("--version")
    assert (p.returncode, p.stdout, p.stderr) == (0, f"dpp {dplusplus.__version__}\n", "")
    assert "--version" in run_dpp("--help").stdout


def test_navigate_scenarios_and_world_options(capsys):
    code, out, _ = run(capsys, "navigate", "--scenario", "paper-dynamic", "--json", "--seed", "5")
    j = json.loads(out)
    assert code == 0 and j["status"] == "reached" and j["collisions"] == 0
    assert j["min_clearance"] >= 1.0 and j["actions"] is None
    code, out2, _ = run(capsys, "navigate", "--scenario", "paper-dynamic", "--json", "--seed", "5")
    assert json.loads(out2)["trajectory"] == j["trajectory"]  # seeded: repeatable
    code, out, _ = run(capsys, "navigate", "--scenario", "paper-robot-dynamic", "--json")
    j = json.loads(out)
    assert code == 0 and set(j["actions"]) <= {"left", "right", "forward", "wait"}
    # Command-line options override the scenario's.
    code, out, _ = run(capsys, "navigate", "--scenario", "paper-robot-dynamic", "--robot", "point", "--json")
    assert code == 0 and json.loads(out)["actions"] is None


@pytest.mark.parametrize(
    "algo",
    [
        "dpp",
        "astar",
        "dijkstra",
        "astar-replan",
        "dstar",
        "dstar-focused",
        "dstar-lite",
        "greedy",
        "lrta",
        "lss-lrta",
        "rtaa",
    ],
)
def test_every_planner_runs_from_the_command_line(capsys, algo):
    maze = "src/dplusplus/world/data/maze-32-32-2.map"
    code, out, err = run(
        capsys,
        "navigate",
        str(Path(__file__).parents[1] / maze),
        "--start",
        "1,1",
        "--goal",
        "30,31",
        "--algo",
        algo,
        "--range",
        "3",
        "--json",
    )
    assert code == 0, err
    assert json.loads(out)["status"] == "reached" and json.loads(out)["algo"] == algo


@pytest.mark.parametrize("sensor", ["window", "los", "ir"])
def test_sensors_and_diffdrive_from_the_command_line(capsys, sensor, tmp_path):
    m = _txt(tmp_path, ["..........", "..######..", "..........", ".........."])
    code, out, err = run(
        capsys,
        "navigate",
        m,
        "--start",
        "0,3",
        "--goal",
        "9,0",
        "--sensor",
        sensor,
        "--robot",
        "diffdrive",
        "--range",
        "3",
        "--json",
    )
    j = json.loads(out)
    assert code == 0, err
    assert j["actions"].count("forward") == j["steps"]


def test_apf_stuck_exit_5(capsys):
    trap = Path(__file__).parents[1] / "src/dplusplus/world/data/u_trap.txt"
    code, out, _ = run(
        capsys, "navigate", str(trap), "--start", "24,24", "--goal", "24,3", "--algo", "apf", "--json"
    )
    assert code == 5 and json.loads(out)["status"] == "stuck"


def test_dynamic_objects_option(capsys, tmp_path):
    m = _txt(tmp_path, ["." * 30] * 30)
    args = [
        "navigate",
        m,
        "--start",
        "0,29",
        "--goal",
        "29,0",
        "--dynamic",
        "6",
        "--dyn-speed",
        "5",
        "--seed",
        "3",
        "--clearance",
        "1",
        "--json",
    ]
    code, out, _ = run(capsys, *args)
    j = json.loads(out)
    assert code == 0 and j["collisions"] == 0
    code, out2, _ = run(capsys, *args)
    assert json.loads(out2)["trajectory"] == j["trajectory"]
    code, _, err = run(capsys, "navigate", m, "--start", "0,29", "--goal", "29,0", "--dyn-speed", "0")
    assert code == 2 and "> 0" in err


def test_an_interrupt_a_library_turns_into_its_own_error_still_ends_interrupted(monkeypatch, capsys):
    # numba's kernel loading, interrupted, raises RuntimeError: the command still ends 130
    import argparse
    import signal

    from dplusplus import cli, interrupts
    from dplusplus.cli import app

    def a_run(interrupt: bool):
        def run(a):
            with app.terminate_as_interrupt():
                try:
                    if interrupt:
                        signal.raise_signal(signal.SIGTERM)
                except KeyboardInterrupt:
                    pass
                raise RuntimeError("no compiled object yet")

        return run

    parser = cli.build_parser
    for interrupt, code, err in ((True, 130, "dpp: interrupted\n"), (False, 70, "internal error")):
        monkeypatch.setattr(interrupts, "INTERRUPTS", [])

        run = a_run(interrupt)

        def build(run=run):
            p = parser()
            commands = next(x for x in p._actions if isinstance(x, argparse._SubParsersAction))
            commands.choices["navigate"].set_defaults(func=run)
            return p

        monkeypatch.setattr(cli, "build_parser", build)
        assert cli._main(["navigate", "--scenario", "paper-robot-maze"]) == code
        assert err in capsys.readouterr().err


def _sigterm_lost_in_a_callback() -> None:
    import ctypes
    import signal

    ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signal.SIGTERM))()


def _sigterm_turned_into_an_error() -> None:
    import signal

    try:
        signal.raise_signal(signal.SIGTERM)
    except KeyboardInterrupt:
        raise RuntimeError("no compiled object yet") from None


@pytest.mark.parametrize("lose", [_sigterm_lost_in_a_callback, _sigterm_turned_into_an_error])
def test_an_interrupt_a_library_loses_or_turns_into_an_error_still_stops_the_run(lose, monkeypatch, capsys):
    """SIGTERM handled inside a ctypes callback (llvmlite's, while numba compiles), where
    CPython hands the KeyboardInterrupt to ``sys.unraisablehook`` and goes on, or turned
    into a library's own error (numba's kernel loading): the loop still ends the run
    interrupted, its JSON written, no traceback printed, and the next run in the process
    is not stopped."""
    from dplusplus.navigation.loop import Navigation

    step, calls = Navigation.step, []

    def step_after_a_lost_signal(self):
        calls.append(1)
        if len(calls) == 2:
            lose()
        return step(self)

    monkeypatch.setattr(Navigation, "step", step_after_a_lost_signal)
    argv = ["navigate", "--scenario", "paper-robot-maze", "--json"]
    assert main(argv) == 130
    out, err = capsys.readouterr()
    assert err.endswith("dpp: interrupted\n") and "Traceback" not in err and "ignored" not in err, err
    run = json.loads(out)
    # lost: the next cycle stops; an error: the cycle it broke
    assert run["status"] == "interrupted" and len(run["trajectory"]) == 3 - (
        lose is _sigterm_turned_into_an_error
    )
    monkeypatch.setattr(Navigation, "step", step)
    assert main(argv) == 0 and json.loads(capsys.readouterr().out)["status"] == "reached"


def test_an_earlier_interrupt_in_the_process_does_not_make_a_later_error_an_interrupt(monkeypatch, capsys):
    """``main`` run again in one process after an interrupted run: an internal error is exit 70."""
    from dplusplus import cli, interrupts

    monkeypatch.setattr(interrupts, "INTERRUPTS", [15])  # what an earlier, interrupted run left

    def build():
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli, "build_parser", build)
    assert cli.main(["plan"]) == 70
    assert "internal error (RuntimeError): a bug" in capsys.readouterr().err


# -- SIGTERM while a command starts --------------------------------------------------------

#: A child that sends itself SIGTERM when it first imports ``WHEN`` (a module of the start-up:
#: numpy while ``dpp`` is imported, datetime while numpy's C core imports it, which turns the
#: interrupt into an ImportError of its own, the simulator while navigate prepares its run,
#: numba when the kernels are loaded), then runs ``dpp navigate`` on the U trap.
_TERM_AT_IMPORT = """
import importlib.abc, signal, sys

class TermAt(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == sys.argv[1]:
            sys.meta_path.remove(self)
            signal.raise_signal(signal.SIGTERM)
        return None

sys.meta_path.insert(0, TermAt())
from dplusplus.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _ended_interrupted(p: subprocess.CompletedProcess) -> bool:
    return (
        p.returncode == 130
        and p.stderr.splitlines()[-1:] == ["dpp: interrupted"]
        and "Traceback" not in p.stderr
    )


@pytest.mark.parametrize("when", ["numpy", "datetime", "dplusplus.simulation.navigate", "numba"])
def test_sigterm_while_the_command_starts_ends_it_interrupted(when):
    """SIGTERM in the start-up (imports, the run's preparation, the kernels' loading) is
    Ctrl-C's exit 130 with one line, not a process killed by the signal."""
    from helpers import U_TRAP_RUN, subprocess_env

    p = subprocess.run(
        [sys.executable, "-c", _TERM_AT_IMPORT, when, *U_TRAP_RUN, "--json"],
        capture_output=True,
        text=True,
        env=subprocess_env(),
        timeout=120,
        check=False,
    )
    assert _ended_interrupted(p), (p.returncode, p.stderr)
    assert p.stdout == ""  # interrupted before any run: no result


#: ``python -m term_in_exec``: ``dpp plan`` whose parser is built by code run from a string (as
#: namedtuple's and dataclasses' are, while numba is imported) that gets SIGTERM.
_TERM_IN_EXEC = """
import sys
from dplusplus import cli

def build_parser():
    exec("import signal; signal.raise_signal(signal.SIGTERM)", {})

cli.build_parser = build_parser
sys.exit(cli.main(["plan"]))
"""


def test_sigterm_inside_code_run_from_a_string_ends_with_130_under_python_m(tmp_path):
    """A SIGTERM that interrupts ``exec`` of a string is caught like any other, and the process
    run by ``python -m`` ends with exit 130, not killed by SIGINT (-2) as CPython would end it
    after an interrupt left such code."""
    from helpers import subprocess_env

    (tmp_path / "term_in_exec.py").write_text(_TERM_IN_EXEC)
    env = subprocess_env()
    env["PYTHONPATH"] += f"{os.pathsep}{tmp_path}"
    p = subprocess.run(
        [sys.executable, "-m", "term_in_exec"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
        check=False,
    )
    assert _ended_interrupted(p), (p.returncode, p.stderr)


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler of SIGTERM installed (Linux's /proc)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:  # it has ended
        return True
    caught = next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught, 16) >> (15 - 1) & 1)  # SIGTERM is signal 15: bit 14


@pytest.mark.skipif(
    not Path("/proc/self/status").exists(), reason="reads a process's signal handlers in /proc"
)
@pytest.mark.parametrize("delay_s", [0.0, 0.02, 0.05, 0.1, 0.2, 0.4])
def test_sigterm_at_any_moment_once_dpp_runs_ends_it_interrupted_or_done(delay_s):
    """``python -m dplusplus.cli navigate``, SIGTERM ``delay_s`` after the handler is in place
    (the process's own signal mask says so; before that the interpreter is still starting):
    interrupted (130, one line) or, had it finished, reached."""
    from helpers import U_TRAP_RUN, spawn_dpp, wait_until

    p = spawn_dpp(*U_TRAP_RUN, "--json")
    try:
        wait_until(lambda: _catches_sigterm(p.pid), 60, "dpp to install its SIGTERM handler", interval=0.001)
        time.sleep(delay_s)  # any moment of the start-up or the run will do: none may fail
        p.terminate()
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    done = subprocess.CompletedProcess(p.args, p.returncode, out, err)
    assert _ended_interrupted(done) or (p.returncode == 0 and json.loads(out)["status"] == "reached"), (
        p.returncode,
        err,
    )


def test_the_package_s_names_resolve_on_first_use_and_are_listed():
    """``dplusplus.cli`` loads its re-exported names when first read (so that it is light at
    import): each resolves to the object of the module that holds it."""
    import importlib

    from dplusplus import cli

    assert set(cli.__all__) <= set(dir(cli))
    for name in cli.__all__:
        if name in cli._EXPORTS:  # loaded on first use from the module that holds it
            holder = importlib.import_module(f"dplusplus.cli.{cli._EXPORTS[name]}")
            assert getattr(cli, name) is getattr(holder, name.removeprefix("_")), name
        else:  # imported when the package is (the exit codes) or defined in it
            assert name in vars(cli), name
    assert [m.__name__ for m in cli.COMMANDS][:2] == ["dplusplus.cli.plan", "dplusplus.cli.navigate"]
    with pytest.raises(AttributeError):
        cli.no_such_name  # noqa: B018
