# The public names of the subpackage, for type checkers; at run time they are
# loaded on first use (``lazy_loader.attach_stub`` reads this file).
from .navigate import IllegalMoveError as IllegalMoveError
from .navigate import NavResult as NavResult
from .navigate import Simulator as Simulator
from .navigate import check_move as check_move
from .navigate import navigate as navigate
from .world_body import WorldBody as WorldBody
