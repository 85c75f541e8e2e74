"""Planners: the shared grid-search kernel, known-map optima, D++ and its rivals.

Every navigation planner implements :class:`~dplusplus.planners.base.Planner`;
:func:`~dplusplus.planners.registry.make_planner` builds one by its CLI name
(a planner joins with :func:`~dplusplus.planners.registry.register_planner`).
The names (listed in ``__init__.pyi``) are loaded on first use, so that reading
the registry (the command line's choices) loads no kernel.
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
