"""Shared test helpers: where the real Moving AI data is."""

from __future__ import annotations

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
