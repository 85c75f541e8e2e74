"""The suite's fixtures and hooks; the plain helpers they use are in helpers.py."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

import helpers
from helpers import BUNDLED_MOVINGAI, REPO, full_movingai


@pytest.fixture(autouse=True)
def _bundled_movingai_by_default(monkeypatch):
    """Every test (and its child processes) finds the bundled files through DPP_MOVINGAI,
    whatever the run was started with; the full set's tests ask for it by name."""
    monkeypatch.setenv("DPP_MOVINGAI", str(BUNDLED_MOVINGAI))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In CI (``CI`` set) a skipped test fails: the set-up installs every tool the suite
    needs, so a skip there would hide a test that did not run."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("CI") and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped in CI: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """The same for a whole module skipped at import (``pytest.importorskip``)."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("CI"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped in CI: {reason}"


@pytest.fixture(scope="session")
def movingai() -> Path:
    """The bundled Moving AI files (tests/data/movingai)."""
    return BUNDLED_MOVINGAI


@pytest.fixture
def movingai_full(monkeypatch) -> Path:
    """The full Moving AI set, also in DPP_MOVINGAI for the test; skipped without it."""
    root = full_movingai()
    monkeypatch.setenv("DPP_MOVINGAI", str(root))
    return root


@pytest.fixture(scope="session")
def built() -> str:
    """``make -C firmware`` (the firmware image and the simavr harness), once a run; its output."""
    out = subprocess.run(
        ["make", "-C", str(REPO / "firmware")], capture_output=True, text=True, timeout=600, check=False
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture
def procs():
    """Child processes a test starts; each is killed (if still running) and reaped after it."""
    started: list[subprocess.Popen] = []
    yield started
    for p in started:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


@pytest.fixture
def start_monitor(procs):
    """``start_monitor(*args)``: ``dpp monitor --port 0 ARGS`` started as a child process,
    killed after the test; returns its (process, URL, port) once it printed the URL."""
    return lambda *args: helpers.start_monitor(procs, *args)
