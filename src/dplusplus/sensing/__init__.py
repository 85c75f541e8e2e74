"""What the robot knows and how it learns it: the knowledge map, sensors and
the clearance (inflation) layer."""

from .clearance import Clearance
from .ir import PAPER_BEAMS, IRBeam, IRSensor
from .knowledge import Knowledge
from .los import LineOfSightSensor
from .registry import SENSORS, make_sensor
from .sensors import Sensor, WindowSensor

__all__ = ["Clearance", "IRBeam", "IRSensor", "Knowledge", "LineOfSightSensor", "PAPER_BEAMS",
           "SENSORS", "Sensor", "WindowSensor", "make_sensor"]
