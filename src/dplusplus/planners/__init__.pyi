# The public names of the subpackage, for type checkers; at run time they are
# loaded on first use (``lazy_loader.attach_stub`` reads this file).
from .base import Decision as Decision
from .base import LooksAhead as LooksAhead
from .base import Named as Named
from .base import Planner as Planner
from .base import PlannerBase as PlannerBase
from .base import PlanResult as PlanResult
from .base import Problem as Problem
from .base import SearchView as SearchView
from .base import ShowsSearch as ShowsSearch
from .base import Status as Status
from .base import TagsStates as TagsStates
from .dpp import DPlusPlus as DPlusPlus
from .dppm import DPlusPlusM as DPlusPlusM
from .dstar import DStar as DStar
from .dstar_lite import DStarLite as DStarLite
from .local import GreedyBestFirst as GreedyBestFirst
from .local import PotentialField as PotentialField
from .optimal import AStarReplan as AStarReplan
from .optimal import GridSearch as GridSearch
from .optimal import KnownMapPlanner as KnownMapPlanner
from .optimal import plan as plan
from .realtime import LRTAStar as LRTAStar
from .realtime import LSSLRTAStar as LSSLRTAStar
from .realtime import RTAAStar as RTAAStar
from .registry import PLANNERS as PLANNERS
from .registry import make_planner as make_planner
