# The public names of the subpackage, for type checkers; at run time they are
# loaded on first use (``lazy_loader.attach_stub`` reads this file).
from .clearance import Clearance as Clearance
from .ir import PAPER_BEAMS as PAPER_BEAMS
from .ir import IRBeam as IRBeam
from .ir import IRSensor as IRSensor
from .knowledge import Knowledge as Knowledge
from .los import LineOfSightSensor as LineOfSightSensor
from .noise import PROFILES as PROFILES
from .noise import SHARP_MODELS as SHARP_MODELS
from .noise import RangerNoise as RangerNoise
from .noise import SharpModel as SharpModel
from .noise import parse_profile as parse_profile
from .occupancy import OccupancyGrid as OccupancyGrid
from .registry import SENSORS as SENSORS
from .registry import make_sensor as make_sensor
from .sensors import Sensor as Sensor
from .sensors import WindowSensor as WindowSensor
