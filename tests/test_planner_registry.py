"""The planner registry: specs registered by decorator, built with the options they declare."""

from __future__ import annotations

import pytest

from dplusplus.errors import InputError
from dplusplus.planners import registry
from dplusplus.planners.base import LooksAhead, PlannerBase
from dplusplus.planners.registry import PLANNERS, PlannerSpec, make_planner, needs_known_map

#: name -> (class name, the options it declares, known map), as the CLI documents them
EXPECTED = {
    "dpp": ("DPlusPlus", {"detective_range", "connectivity", "mark_old"}, False),
    "dppm": ("DPlusPlusM", {"detective_range", "connectivity"}, False),
    "astar": ("KnownMapPlanner", {"connectivity"}, True),
    "dijkstra": ("KnownMapPlanner", {"connectivity"}, True),
    "astar-replan": ("AStarReplan", {"connectivity"}, False),
    "dstar": ("DStar", {"connectivity"}, False),
    "dstar-focused": ("DStar", {"connectivity"}, False),
    "dstar-lite": ("DStarLite", {"connectivity"}, False),
    "apf": ("PotentialField", {"connectivity"}, False),
    "greedy": ("GreedyBestFirst", {"connectivity"}, False),
    "lrta": ("LRTAStar", {"connectivity", "lookahead"}, False),
    "lss-lrta": ("LSSLRTAStar", {"connectivity", "lookahead"}, False),
    "rtaa": ("RTAAStar", {"connectivity", "lookahead"}, False),
}


def test_every_planner_is_registered_once_in_the_cli_order():
    assert list(PLANNERS) == list(EXPECTED)
    assert ", ".join(PLANNERS).startswith("dpp, dppm, astar")
    for name, spec in PLANNERS.items():
        assert isinstance(spec, PlannerSpec) and spec.name == name and spec.description


@pytest.mark.parametrize("name", list(EXPECTED))
def test_a_spec_builds_its_planner_with_the_options_it_declares(name):
    cls, options, known = EXPECTED[name]
    spec = PLANNERS[name]
    assert spec.options == options and spec.known_map is known and needs_known_map(name) is known
    p = make_planner(name, detective_range=3, connectivity=4, lookahead=5, mark_old="observed")
    assert type(p).__name__ == cls and p.name == name and p.connectivity == 4
    assert p.detective_range == (3 if "detective_range" in options else 0)
    if "lookahead" in options:
        default = make_planner(name)
        assert isinstance(p, LooksAhead) and isinstance(default, LooksAhead)
        assert p.lookahead == 5 and default.lookahead == type(p)().lookahead
    else:
        assert not isinstance(p, LooksAhead)
    if "mark_old" in options:
        assert p.mark_old == "observed"


def test_an_option_a_planner_does_not_declare_is_not_passed():
    # dppm takes no mark_old: a value the D++ planner would refuse does not reach it
    assert make_planner("dppm", mark_old="no such rule").name == "dppm"
    with pytest.raises(InputError):
        make_planner("dpp", mark_old="no such rule")


def test_an_unknown_name_is_an_input_error_naming_the_known_planners():
    for call in (lambda: make_planner("dpp2"), lambda: needs_known_map("dpp2")):
        with pytest.raises(InputError, match=r"unknown planner 'dpp2'; known: dpp, dppm, astar, .*rtaa"):
            call()


def test_a_decorated_factory_is_registered_and_built(monkeypatch):
    monkeypatch.setattr(registry, "PLANNERS", dict(PLANNERS))
    got = {}

    class Mine(PlannerBase):
        name = "mine"

        def __init__(self, connectivity: int) -> None:
            self.connectivity = connectivity

    @registry.register_planner("mine", options=("connectivity", "lookahead"), description="a test planner")
    def mine(connectivity: int, lookahead: int | None) -> Mine:
        got.update(connectivity=connectivity, lookahead=lookahead)
        return Mine(connectivity)

    assert "mine" in registry.PLANNERS and "mine" not in PLANNERS
    p = registry.make_planner("mine", detective_range=7, connectivity=4, mark_old="observed")
    assert isinstance(p, Mine) and p.connectivity == 4
    assert got == {"connectivity": 4, "lookahead": None}
    assert not registry.needs_known_map("mine")
    with pytest.raises(ValueError, match="registered already"):
        registry.register_planner("mine")(mine)
    with pytest.raises(ValueError, match="unknown options speed"):
        registry.register_planner("other", options=("speed",))
