"""What the robot knows and how it learns it: the knowledge map, sensors and
the clearance (inflation) layer.

The names (listed in ``__init__.pyi``) are loaded on first use, so that the
sensor registry can be listed (``dpp --help``) without loading numba.
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
