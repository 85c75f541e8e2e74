"""What every navigation planner shares: the Planner attributes, keyword-only
Decisions, one set of statuses and one set of kernel return codes."""

from __future__ import annotations

import numpy as np
import pytest

from dplusplus import Decision, Grid, navigate, plan
from dplusplus.planners import codes
from dplusplus.planners.base import Planner, Status
from dplusplus.planners.registry import PLANNERS, make_planner

DECISION_STATUSES = {Status.MOVE, Status.WAIT, Status.UNREACHABLE, Status.STUCK}


def test_decision_fields_are_keyword_only():
    with pytest.raises(TypeError):
        Decision((1, 2), "move")  # type: ignore[misc]
    d = Decision(move=(1, 2))
    assert d.status is Status.MOVE and d.closed == 0 and d.waypoint is None


def test_kernel_codes_are_distinct_and_map_to_decision_statuses():
    values = [codes.MOVE, codes.UNREACHABLE, codes.STUCK, codes.NEED_CAPACITY]
    assert len(set(values)) == len(values) and all(type(v) is int for v in values)
    assert codes.to_status(codes.MOVE) is Status.MOVE
    assert codes.to_status(codes.UNREACHABLE) is Status.UNREACHABLE
    assert codes.to_status(codes.STUCK) is Status.STUCK
    with pytest.raises(RuntimeError):
        codes.to_status(codes.NEED_CAPACITY)


def test_the_kernel_modules_use_the_shared_codes():
    from dplusplus.planners import dpp, dppm, local, realtime

    for module in (dpp, dppm, local, realtime):
        for name in ("MOVE", "UNREACHABLE", "STUCK", "NEED_CAPACITY"):
            if hasattr(module, name):
                assert getattr(module, name) == getattr(codes, name), (module.__name__, name)


@pytest.mark.parametrize("name", list(PLANNERS))
def test_every_planner_has_the_interface_attributes(name):
    p = make_planner(name, detective_range=4, connectivity=4)
    assert isinstance(p, Planner)
    assert p.connectivity == 4
    assert p.detective_range == (4 if name in ("dpp", "dppm") else 0)
    p.reset(6, 5, (0, 0), (5, 4))
    p.decide(np.zeros((5, 6), dtype=np.uint8), (0, 0))
    if name in ("dpp", "dppm"):
        assert p.old_mask.shape == (5, 6) and p.old_mask.dtype == bool and p.old_mask[0, 0]
    else:
        assert p.old_mask is None


def _drive(p, state: np.ndarray, start, goal, limit: int = 400) -> list[Decision]:
    """Decide and move on fully known ``state`` until no move or the goal."""
    h, w = state.shape
    p.reset(w, h, start, goal)
    here, out = start, []
    while here != goal and len(out) < limit:
        d = p.decide(state, here)
        out.append(d)
        if d.move is None:
            break
        here = d.move
    return out


@pytest.mark.parametrize("name", list(PLANNERS))
def test_decision_statuses_are_the_documented_four(name):
    open_map = np.zeros((8, 8), dtype=np.uint8)
    boxed = open_map.copy()
    boxed[3:6, 3] = boxed[3:6, 5] = boxed[3, 3:6] = boxed[5, 3:6] = 1  # goal (4, 4) walled in
    seen = set()
    for state, goal in ((open_map, (7, 7)), (boxed, (4, 4))):
        for d in _drive(make_planner(name, detective_range=2), state, (0, 0), goal):
            assert isinstance(d.status, Status)
            assert (d.move is None) == (d.status is not Status.MOVE), d
            seen.add(d.status)
    assert seen <= DECISION_STATUSES and Status.MOVE in seen


def test_incremental_planners_wait_at_the_goal():
    for name in ("dstar", "dstar-focused", "dstar-lite"):
        p = make_planner(name)
        p.reset(3, 3, (0, 0), (2, 2))
        d = p.decide(np.zeros((3, 3), dtype=np.uint8), (2, 2))
        assert d.status is Status.WAIT and d.move is None and d.plan_cost == 0.0


def test_navigation_statuses_are_status_members():
    r = navigate(Grid.empty(6, 6), (0, 0), (5, 5), make_planner("dpp"))
    assert r.status == Status.REACHED
    res = plan(Grid.empty(4, 4), (0, 0), (3, 3))
    assert res.status is Status.FOUND and res.to_json()["status"] == "found"


def test_navigate_refuses_an_object_that_is_not_a_planner():
    from dplusplus import Grid, navigate

    class Half:  # reset and decide, but none of the Planner attributes
        def reset(self, *a):
            pass

        def decide(self, *a):
            return None

    for bad, words in ((None, "NoneType"), (Half(), "missing name, connectivity, detective_range, old_mask")):
        with pytest.raises(TypeError, match=r"expected a dplusplus\.Planner") as e:
            navigate(Grid.empty(4, 4), (0, 0), (3, 3), bad)
        assert words in str(e.value)


@pytest.mark.parametrize("name", list(PLANNERS))
def test_the_optional_capabilities_are_protocols(name):
    from dplusplus.planners.base import LooksAhead, Named, ShowsSearch, TagsStates

    p = make_planner(name, detective_range=3)
    assert isinstance(p, Named) and isinstance(p, ShowsSearch)
    assert isinstance(p, LooksAhead) == (name in ("lrta", "lss-lrta", "rtaa"))
    p.reset(6, 5, (0, 0), (5, 4))
    d = p.decide(np.zeros((5, 6), dtype=np.uint8), (0, 0))
    view = p.last_search((0, 0), d)
    assert view is None or view.path is None or tuple(view.path[0]) == (0, 0)
    assert isinstance(p, TagsStates) == (name in ("dstar", "dstar-focused"))
    if isinstance(p, TagsStates):
        assert p.t.shape == (30,) and p.t[4 * 6 + 5] != 0  # the goal (5, 4): OPEN or CLOSED


def test_an_object_without_the_capability_is_not_taken_for_one():
    from dplusplus.planners.base import LooksAhead, Named, ShowsSearch, TagsStates

    class Bare:
        pass

    assert not any(isinstance(Bare(), c) for c in (Named, ShowsSearch, LooksAhead, TagsStates))
