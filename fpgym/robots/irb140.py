"""ABB IRB140 parameters, each number with its provenance.

Kinematics: the standard-DH table with ABB's zero pose (ARTE ``irb140`` parameters; the ROS-Industrial
``abb_irb140_support`` URDF gives the same joint origins: joint 2 at (0.07, 0, 0.352) m, a2 = 0.36 m,
d4 = 0.38 m, flange 0.065 m beyond the wrist): at q = 0 the upper arm is vertical and the forearm points along
+x, the flange at (0.515, 0, 0.712) m. Joint ranges and maximum speeds: ABB's product specification (IRB 140,
as in the ROS-Industrial / ARTE data). Corke's toolbox drops the zero-pose offsets and its IRB140 dynamics are
broken, so they are not used.

Dynamics: **synthetic**. No trusted per-link masses exist; the values below are plausible (links as solid
cylinders/rods, a total of 98 kg with the 35 kg base) and labelled as such. The drives are a stiff position
servo per joint (the IRC5's inner loop, which the user cannot modify), also synthetic.
"""

from __future__ import annotations

import numpy as np

from fpgym.robots.model import Inertial, Pose, PositionServo, RobotParams, joints_from_standard_dh

JOINT_NAMES = [f"joint{i}" for i in range(1, 7)]
DEG = np.pi / 180

# ABB IRB 140 product specification: axis ranges [deg] and maximum speeds [deg/s].
RANGES_DEG = [(-180, 180), (-90, 110), (-230, 50), (-200, 200), (-115, 115), (-400, 400)]
MAX_SPEED_DEG_S = [200, 200, 260, 360, 360, 450]
# [synthetic] servo stiffness/damping and reflected motor inertia per joint (about 20 Hz, well damped)
_SERVO = [
    (6e4, 1.2e3, 0.8),
    (6e4, 1.2e3, 0.8),
    (3e4, 6e2, 0.4),
    (3e3, 60.0, 0.05),
    (3e3, 60.0, 0.05),
    (1e3, 20.0, 0.02),
]
_EFFORT = [300.0, 300.0, 200.0, 60.0, 60.0, 30.0]  # [synthetic] N·m

TOOL_LENGTH_M = 0.12  # [assumption] probe from the flange to the TCP (sensor + tool)
TOOL_MASS_KG = 0.4  # [assumption] JR3 sensor + probe
TOOL_TIP_RADIUS_M = 0.005  # [assumption] rounded probe tip


PEG_RADIUS_M = 0.010  # [assumption] the insertion task's peg: Ø 20 mm
PEG_HALF_LENGTH_M = 0.03  # [assumption] 60 mm long, its flat end is the TCP


def irb140(peg: bool = False) -> RobotParams:
    """The IRB140 with a JR3-like wrist sensor and a probe — or, with ``peg``, a cylindrical peg (module
    docstring)."""
    # Standard DH rows (d_i, a_i, α_i) and offsets θ_i − q_i [ARTE irb140: θ = (q1, q2 − π/2, q3, q4, q5, q6 + π)].
    table = [
        (0.352, 0.070, -np.pi / 2),
        (0.0, 0.360, 0.0),
        (0.0, 0.0, -np.pi / 2),
        (0.380, 0.0, np.pi / 2),
        (0.0, 0.0, -np.pi / 2),
        (0.065, 0.0, 0.0),
    ]
    offsets = [0.0, -np.pi / 2, 0.0, 0.0, 0.0, np.pi]
    # [synthetic] link inertias in DH frame i (frame i sits at the distal end of link i)
    links = [
        Inertial.solid_cylinder(27.0, 0.12, 0.35, 1, [-0.035, 0.18, 0.0]),  # column, along y1 (= −z0 side)
        Inertial.solid_cylinder(16.0, 0.07, 0.36, 0, [-0.18, 0.0, 0.05]),  # upper arm along x2
        Inertial.solid_cylinder(13.0, 0.07, 0.20, 1, [0.0, 0.05, 0.0]),  # elbow housing
        Inertial.solid_cylinder(4.0, 0.05, 0.30, 1, [0.0, 0.15, 0.0]),  # forearm along −y4 (towards the elbow)
        Inertial.solid_sphere(2.0, 0.05, [0.0, 0.0, 0.0]),  # wrist
        Inertial.solid_cylinder(0.3, 0.04, 0.02, 2, [0.0, 0.0, -0.01]),  # flange
    ]
    limits = [(lo * DEG, hi * DEG) for lo, hi in RANGES_DEG]
    joints, frames = joints_from_standard_dh(table, links, limits, JOINT_NAMES, offsets=offsets)
    drives = tuple(
        PositionServo(kp=kp, kv=kv, armature=arm, max_speed=v * DEG, effort_max=e)
        for (kp, kv, arm), v, e in zip(_SERVO, MAX_SPEED_DEG_S, _EFFORT)
    )
    tool = Inertial.solid_cylinder(TOOL_MASS_KG, 0.03, TOOL_LENGTH_M, 2, [0.0, 0.0, 0.04])
    return RobotParams(
        name="irb140_peg" if peg else "irb140",
        joints=joints,
        drives=drives,
        mount=Pose(),
        tool=frames[-1] * Pose(pos=np.array([0.0, 0.0, TOOL_LENGTH_M])),
        tool_radius_m=PEG_RADIUS_M if peg else TOOL_TIP_RADIUS_M,
        tool_mass=tool.transformed(frames[-1]),
        provenance=(
            "kinematics: standard DH with ABB's zero pose (ARTE irb140; ROS-Industrial abb_irb140_support)",
            "ranges and max speeds: ABB IRB 140 product specification",
            "masses, inertias, servo gains: synthetic (total 98 kg with a 35 kg base)",
        ),
        ik_seed=(0.0, 0.4, 0.3, 0.0, 0.9, 0.0),  # tool pointing down over (0.5, 0, 0.25) m: Jacobian cond ≈ 8
        flange=frames[-1],
        peg_half_length_m=PEG_HALF_LENGTH_M if peg else 0.0,
    )
