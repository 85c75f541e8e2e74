"""Every navigation planner by its CLI name, built with one call.

Each planner is one small factory registered with :func:`register_planner`;
the factories import their planner's module only when called, so that listing
the names (``dpp navigate --help``) loads no kernel.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TypeVar

from ..errors import InputError
from .base import Planner

#: the options every factory may take, as :func:`make_planner` names them
OPTIONS = ("detective_range", "connectivity", "lookahead", "mark_old")

_Factory = TypeVar("_Factory", bound=Callable[..., Planner])


@dataclass(frozen=True)
class PlannerSpec:
    """A planner as the registry knows it.

    Attributes
    ----------
    name : str
        The CLI name (``dpp navigate --algo NAME``).
    factory : callable
        Builds the planner; called with the keyword arguments of ``options`` only.
    options : frozenset of str
        Which of :data:`OPTIONS` the factory takes; the others do not apply to
        the planner and are dropped.
    known_map : bool
        Whether the planner plans on the whole map, given before the run
        (Dijkstra and A* as the paper runs them).
    description : str
        One line for listings.
    """

    name: str
    factory: Callable[..., Planner]
    options: frozenset[str] = frozenset()
    known_map: bool = False
    description: str = ""

    def build(
        self,
        *,
        detective_range: int = 10,
        connectivity: int = 8,
        lookahead: int | None = None,
        mark_old: str = "closed",
    ) -> Planner:
        """Call the factory with the options it takes, out of the common ones."""
        given = {
            "detective_range": detective_range,
            "connectivity": connectivity,
            "lookahead": lookahead,
            "mark_old": mark_old,
        }
        return self.factory(**{k: v for k, v in given.items() if k in self.options})


#: name -> :class:`PlannerSpec`, in registration order; filled by :func:`register_planner`
PLANNERS: dict[str, PlannerSpec] = {}


def register_planner(
    name: str, *, options: Iterable[str] = (), known_map: bool = False, description: str = ""
) -> Callable[[_Factory], _Factory]:
    """Register the decorated factory as the planner called ``name``.

    Parameters
    ----------
    name : str
        The planner's CLI name; a name is registered once.
    options : iterable of str
        The common options (of :data:`OPTIONS`) the factory takes as keywords.
    known_map : bool
        Whether the planner needs the whole map before the run.
    description : str
        One line for listings.

    Returns
    -------
    callable
        The decorator; it returns the factory unchanged.

    Raises
    ------
    ValueError
        For a name registered already or an option not in :data:`OPTIONS`.
    """
    taken = frozenset(options)
    if not taken <= set(OPTIONS):
        bad = sorted(taken - set(OPTIONS))
        raise ValueError(f"planner {name!r}: unknown options {', '.join(bad)}; known: {', '.join(OPTIONS)}")

    def register(factory: _Factory) -> _Factory:
        if name in PLANNERS:
            raise ValueError(f"planner {name!r} is registered already")
        PLANNERS[name] = PlannerSpec(name, factory, taken, known_map, description)
        return factory

    return register


def _lookahead(lookahead: int | None) -> dict[str, int]:
    # None: the planner's own default depth
    return {} if lookahead is None else {"lookahead": lookahead}


@register_planner(
    "dpp",
    options=("detective_range", "connectivity", "mark_old"),
    description="D++: Dijkstra inside a DETECTIVE RANGE, NEW/OLD cells, a WAYPOINT",
)
def _dpp(detective_range: int, connectivity: int, mark_old: str) -> Planner:
    from .dpp import DPlusPlus

    return DPlusPlus(detective_range, connectivity=connectivity, mark_old=mark_old)


@register_planner(
    "dppm",
    options=("detective_range", "connectivity"),
    description="D++M: D++'s window with a memory and a per-cycle budget",
)
def _dppm(detective_range: int, connectivity: int) -> Planner:
    from .dppm import DPlusPlusM

    return DPlusPlusM(detective_range, connectivity=connectivity)


@register_planner(
    "astar", options=("connectivity",), known_map=True, description="A* on the whole map, given"
)
def _astar(connectivity: int) -> Planner:
    from .optimal import KnownMapPlanner

    return KnownMapPlanner("astar", connectivity=connectivity)


@register_planner(
    "dijkstra", options=("connectivity",), known_map=True, description="Dijkstra on the whole map, given"
)
def _dijkstra(connectivity: int) -> Planner:
    from .optimal import KnownMapPlanner

    return KnownMapPlanner("dijkstra", connectivity=connectivity)


@register_planner(
    "astar-replan", options=("connectivity",), description="replanning A* on what the robot knows"
)
def _astar_replan(connectivity: int) -> Planner:
    from .optimal import AStarReplan

    return AStarReplan(connectivity=connectivity)


@register_planner("dstar", options=("connectivity",), description="D* (Stentz 1994)")
def _dstar(connectivity: int) -> Planner:
    from .dstar import DStar

    return DStar(connectivity=connectivity)


@register_planner("dstar-focused", options=("connectivity",), description="focussed D* (Stentz 1995)")
def _dstar_focused(connectivity: int) -> Planner:
    from .dstar import DStar

    return DStar(connectivity=connectivity, focused=True)


@register_planner("dstar-lite", options=("connectivity",), description="D* Lite (Koenig and Likhachev 2002)")
def _dstar_lite(connectivity: int) -> Planner:
    from .dstar_lite import DStarLite

    return DStarLite(connectivity=connectivity)


@register_planner("apf", options=("connectivity",), description="artificial potential field (Khatib 1986)")
def _apf(connectivity: int) -> Planner:
    from .local import PotentialField

    return PotentialField(connectivity=connectivity)


@register_planner("greedy", options=("connectivity",), description="greedy best-first search")
def _greedy(connectivity: int) -> Planner:
    from .local import GreedyBestFirst

    return GreedyBestFirst(connectivity=connectivity)


@register_planner(
    "lrta", options=("connectivity", "lookahead"), description="Learning Real-Time A* (Korf 1990)"
)
def _lrta(connectivity: int, lookahead: int | None) -> Planner:
    from .realtime import LRTAStar

    return LRTAStar(connectivity=connectivity, **_lookahead(lookahead))


@register_planner(
    "lss-lrta", options=("connectivity", "lookahead"), description="LSS-LRTA* (Koenig and Sun 2009)"
)
def _lss_lrta(connectivity: int, lookahead: int | None) -> Planner:
    from .realtime import LSSLRTAStar

    return LSSLRTAStar(connectivity=connectivity, **_lookahead(lookahead))


@register_planner(
    "rtaa",
    options=("connectivity", "lookahead"),
    description="Real-Time Adaptive A* (Koenig and Likhachev 2006)",
)
def _rtaa(connectivity: int, lookahead: int | None) -> Planner:
    from .realtime import RTAAStar

    return RTAAStar(connectivity=connectivity, **_lookahead(lookahead))


def _spec(name: str) -> PlannerSpec:
    try:
        return PLANNERS[name]
    except KeyError:
        raise InputError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}") from None


def needs_known_map(name: str) -> bool:
    """Dijkstra and A* as the paper runs them need the whole map first.

    Raises
    ------
    InputError
        For an unknown name.
    """
    return _spec(name).known_map


def make_planner(
    name: str,
    *,
    detective_range: int = 10,
    connectivity: int = 8,
    lookahead: int | None = None,
    mark_old: str = "closed",
) -> Planner:
    """Build the planner called ``name`` (see :data:`PLANNERS`).

    Parameters
    ----------
    name : str
        A registered name.
    detective_range, connectivity, lookahead, mark_old
        The common options; each planner takes those its :class:`PlannerSpec`
        names and ignores the rest (``lookahead=None``: the planner's default).

    Raises
    ------
    InputError
        For an unknown name (the message names the known ones) or a bad value.
    """
    return _spec(name).build(
        detective_range=detective_range, connectivity=connectivity, lookahead=lookahead, mark_old=mark_old
    )
