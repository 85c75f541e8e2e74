"""Maps: the shared :class:`Grid` model and readers/writers for map formats."""

from .ascii import read_ascii_map, write_ascii_map
from .grid import BLOCKED, FREE, UNKNOWN, Grid, MapError, as_grid
from .image import read_image_map, write_image_map
from .io import LOAD_EXTENSIONS, SAVE_EXTENSIONS, data_path, load_map, save_map, shipped_maps
from .movingai import (
    ScenProblem,
    check_scen_against_map,
    read_movingai_map,
    read_scen,
    scen_map_path,
    write_movingai_map,
)
from .rosmap import read_ros_map, write_ros_map

__all__ = [
    "BLOCKED",
    "FREE",
    "LOAD_EXTENSIONS",
    "SAVE_EXTENSIONS",
    "UNKNOWN",
    "Grid",
    "MapError",
    "ScenProblem",
    "as_grid",
    "check_scen_against_map",
    "data_path",
    "load_map",
    "read_ascii_map",
    "read_image_map",
    "read_movingai_map",
    "read_ros_map",
    "read_scen",
    "save_map",
    "scen_map_path",
    "shipped_maps",
    "write_ascii_map",
    "write_image_map",
    "write_movingai_map",
    "write_ros_map",
]
