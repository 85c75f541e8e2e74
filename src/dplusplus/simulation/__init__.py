"""The simulated grid world as a body of the navigation loop: the Simulator, navigate().

The names (listed in ``__init__.pyi``) are loaded on first use, so that the
shipped scenarios can be listed without loading the planners.
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
