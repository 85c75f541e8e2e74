"""The paper's robot as a MuJoCo body.

About 20 x 20 x 30 cm (section 3 of the paper; the dimensions below are
this model's choice): a box chassis, two driven wheels at its rear on hinge
joints with torque-limited motors, a frictionless front caster (and a rear
skid 4 mm above the floor that only touches when the robot pitches back), a
gyro, an encoder on each wheel and six IR ranger sites.

The robot's reference point, the one its pose gives, is the middle of the
wheel axle at floor level: a turn in place turns about it, so a robot centred
in a cell stays there.  The chassis reaches :data:`FRONT_M` ahead of it and
its farthest corner stays within half a cell (15 cm) while it turns, so it
can turn between two walls.

The ranger sites sit on the reference point's vertical, :data:`SENSOR_Z_M`
above the floor, their z axes at the beams' mounting angles: a reading is a
distance from the robot's centre, as the grid model's readings are from the
cell centre (a real sensor's offset from the centre is part of its
calibration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..sensing.ir import IRBeam

#: Wheel radius, m, and the lateral distance of each wheel from the centre line.
WHEEL_R_M = 0.035
HALF_TRACK_M = 0.10
#: Chassis: centre ahead of the axle, half extents (length, width, height), m.
CHASSIS_X_M = 0.02
CHASSIS_HALF_M = (0.09, 0.09, 0.14)
#: How far the chassis reaches ahead of the reference point, m.
FRONT_M = CHASSIS_X_M + CHASSIS_HALF_M[0]
#: Height of the ranger sites above the floor, m.
SENSOR_Z_M = 0.10
#: Masses, kg.
BODY_KG = 1.5
WHEEL_KG = 0.1
#: Caster ball radius, m, and its place ahead of the axle.
CASTER_R_M = 0.012
CASTER_X_M = 0.09


def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def robot_xml(x_m: float, y_m: float, yaw_rad: float, beams: Sequence[IRBeam], *,
              friction: float) -> str:
    """The robot's ``<body>`` at world (x_m, y_m) facing ``yaw_rad``."""
    lx, ly, lz = CHASSIS_HALF_M
    # The chassis floats above the floor: its bottom is 25 mm up.
    cz = 0.025 - WHEEL_R_M + lz
    # Inertia of a box of the body's mass about its centre (the battery low down: COM at 6 cm).
    ixx = BODY_KG * ((2 * ly) ** 2 + 0.12 ** 2) / 12
    iyy = BODY_KG * ((2 * lx) ** 2 + 0.12 ** 2) / 12
    izz = BODY_KG * ((2 * lx) ** 2 + (2 * ly) ** 2) / 12
    sites = []
    for b in beams:
        a = math.radians(b.angle_deg)
        sites.append(f'<site name="ir_{b.name}" pos="{_f(0, 0, SENSOR_Z_M - WHEEL_R_M)}" '
                     f'zaxis="{_f(math.cos(a), math.sin(a), 0)}" size="0.005" group="{4}"/>')
    wheel_ir = WHEEL_KG * WHEEL_R_M ** 2 / 2
    wheels = []
    for name, side in (("left", 1), ("right", -1)):
        wheels.append(
            f'<body name="wheel_{name}" pos="{_f(0, side * HALF_TRACK_M, 0)}">'
            f'<joint name="wheel_{name}" type="hinge" axis="0 1 0" damping="0.0005" armature="0.0001"/>'
            f'<inertial pos="0 0 0" mass="{WHEEL_KG}" diaginertia="{_f(wheel_ir * 0.6, wheel_ir, wheel_ir * 0.6)}"/>'
            f'<geom name="wheel_{name}" class="robot" type="cylinder" size="{_f(WHEEL_R_M, 0.01)}" '
            f'zaxis="0 1 0" friction="{_f(friction, 0.005, 0.0001)}" rgba="0.1 0.1 0.1 1"/>'
            f'</body>')
    return f"""    <body name="robot" pos="{_f(x_m, y_m, WHEEL_R_M)}" euler="{_f(0, 0, yaw_rad)}">
      <freejoint name="robot"/>
      <inertial pos="{_f(CHASSIS_X_M, 0, 0.06 - WHEEL_R_M)}" mass="{BODY_KG}" diaginertia="{_f(ixx, iyy, izz)}"/>
      <geom name="chassis" class="robot" type="box" pos="{_f(CHASSIS_X_M, 0, cz)}" size="{_f(lx, ly, lz)}"
            rgba="0.2 0.45 0.8 1"/>
      <geom name="nose" class="robot" type="box" pos="{_f(FRONT_M - 0.005, 0, cz + lz - 0.03)}"
            size="0.006 0.04 0.02" rgba="0.95 0.8 0.1 1" contype="0" conaffinity="0"/>
      <geom name="caster" class="robot" type="sphere" size="{CASTER_R_M}"
            pos="{_f(CASTER_X_M, 0, CASTER_R_M - WHEEL_R_M)}" condim="1" priority="1" friction="0"
            rgba="0.6 0.6 0.6 1"/>
      <geom name="skid" class="robot" type="sphere" size="{CASTER_R_M}"
            pos="{_f(-0.06, 0, CASTER_R_M - WHEEL_R_M + 0.004)}" condim="1" priority="1" friction="0"
            rgba="0.6 0.6 0.6 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      {chr(10).join('      ' + s for s in sites).lstrip()}
      {chr(10).join('      ' + w for w in wheels).lstrip()}
    </body>"""


def actuators_xml(torque: float) -> str:
    """The two wheel motors, torque limited to ``torque`` N m."""
    return "\n".join(f'    <motor name="{n}" joint="wheel_{n}" ctrlrange="{_f(-torque, torque)}"/>'
                     for n in ("left", "right"))


def sensors_xml() -> str:
    """Gyro (3 values) then the two wheel angles (encoders read them)."""
    return ('    <gyro name="gyro" site="imu"/>\n'
            '    <jointpos name="enc_left" joint="wheel_left"/>\n'
            '    <jointpos name="enc_right" joint="wheel_right"/>')
