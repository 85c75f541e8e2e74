"""Shared test helpers: where the real Moving AI data is."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MOVINGAI = REPO.parent / "shared" / "data" / "movingai"
BUNDLED_MOVINGAI = REPO / "tests" / "data" / "movingai"

# `dpp navigate --json` fields: the run's, then those of the worlds with moving objects.
NAV_FIELDS = {"status", "algo", "start", "goal", "trajectory", "steps", "length", "expanded_total",
              "first_move_s", "cycle_s", "sim_time_s",
              "collisions", "object_collisions", "waits", "min_clearance", "actions"}


def movingai_root() -> Path:
    """``<repo>/../shared/data/movingai`` (as CI lays it out), else the small copies in tests/data."""
    return SHARED_MOVINGAI if SHARED_MOVINGAI.is_dir() else BUNDLED_MOVINGAI


@pytest.fixture(scope="session")
def movingai() -> Path:
    return movingai_root()


def subprocess_env() -> dict:
    """The environment for a ``python -m dplusplus.cli`` child: this checkout's sources,
    no DPP_DEBUG (its tracebacks would change what the tests read)."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    env.pop("DPP_DEBUG", None)
    return env


def run_dpp(*argv: str, timeout: float) -> subprocess.CompletedProcess:
    """Run ``dpp ARGV`` in a child process and capture its output."""
    return subprocess.run([sys.executable, "-m", "dplusplus.cli", *argv], capture_output=True,
                          text=True, timeout=timeout, env=subprocess_env(), check=False)


@pytest.fixture
def procs():
    """Child processes a test starts; each is killed (if still running) and reaped after it."""
    started: list[subprocess.Popen] = []
    yield started
    for p in started:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)

