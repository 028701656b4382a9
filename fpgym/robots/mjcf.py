"""MJCF (MuJoCo XML) of a :class:`~fpgym.robots.model.RobotParams`: bodies, joints, native ``<dcmotor>`` drives.

The fragment is spliced into a scene by :mod:`fpgym.plant.scene`. Every link geom is visual only
(``contype = conaffinity = 0``); the only collision is the tool tip against the workpiece, declared by the
scene as an explicit ``<pair>``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from fpgym.robots.model import DCMotorDrive, Inertial, Pose, PositionServo, RobotParams

TCP_SITE = "tcp"
FT_SITE = "ft_site"
TOOL_BODY = "tool"
TOOL_TIP_GEOM = "tool_tip"


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def _quat(rot: np.ndarray) -> str:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return _vec(q)


def _inertial(link: Inertial) -> str:
    i = 0.5 * (link.inertia + link.inertia.T)
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return f'<inertial pos="{_vec(link.com)}" mass="{link.mass:.17g}" fullinertia="{_vec(full)}"/>'


def robot_bodies(robot: RobotParams) -> str:
    """The robot's kinematic tree as an MJCF ``<body>`` element (to go inside ``<worldbody>``)."""
    open_tags: list[str] = [
        f'<body name="base" pos="{_vec(robot.mount.pos)}" quat="{_quat(robot.mount.rot)}">',
        '<geom name="base_visual" type="cylinder" size="0.09 0.04" pos="0 0 0.04" class="visual"/>',
    ]
    # An industrial controller compensates gravity in its servo loop: with position servos the links (and the
    # tool, whose load data the controller knows) get MuJoCo's gravity compensation.
    gravcomp = ' gravcomp="1"' if isinstance(robot.drives[0], PositionServo) else ""
    for k, joint in enumerate(robot.joints):
        drive = robot.drives[k]
        lo, hi = joint.limits_rad
        p = joint.placement
        open_tags += [
            f'<body name="link{k + 1}" pos="{_vec(p.pos)}" quat="{_quat(p.rot)}"{gravcomp}>',
            f'<joint name="{joint.name}" type="hinge" axis="0 0 1" range="{lo:.17g} {hi:.17g}" '
            f'frictionloss="{drive.joint_coulomb:.17g}"'
            + (f' armature="{drive.armature:.17g}"' if isinstance(drive, PositionServo) else "")
            + "/>",
            _inertial(joint.link),
            f'<geom type="cylinder" size="{"0.045 0.04" if k < 3 else "0.028 0.025"}" class="visual"/>',
        ]
        if np.linalg.norm(joint.visual_to) > 1e-9:
            open_tags.append(
                f'<geom type="capsule" fromto="0 0 0 {_vec(joint.visual_to)}" size="0.035" class="visual"/>'
            )
    tcp = _inverse(robot.flange) * robot.tool  # the TCP in the tool body (= flange) frame
    peg = robot.peg_half_length_m > 0
    tip_offset = robot.peg_half_length_m if peg else robot.tool_radius_m
    tip_center = tcp.act([0.0, 0.0, -tip_offset])
    tool_start = tcp.act([0.0, 0.0, -tip_offset - 0.06])
    if peg:
        tip_geom = (
            f'<geom name="{TOOL_TIP_GEOM}" type="cylinder" pos="{_vec(tip_center)}" quat="{_quat(tcp.rot)}" '
            f'size="{robot.tool_radius_m:.17g} {robot.peg_half_length_m:.17g}" contype="0" conaffinity="0" '
            'rgba="0.8 0.8 0.85 1"/>'
        )
    else:
        tip_geom = (
            f'<geom name="{TOOL_TIP_GEOM}" type="sphere" pos="{_vec(tip_center)}" '
            f'size="{robot.tool_radius_m:.17g}" contype="0" conaffinity="0" rgba="0.9 0.2 0.2 1"/>'
        )
    flange = robot.flange
    tool = [
        f'<body name="{TOOL_BODY}" pos="{_vec(flange.pos)}" quat="{_quat(flange.rot)}"{gravcomp}>',
        _inertial(robot.tool_mass.transformed(_inverse(flange))),
        f'<site name="{FT_SITE}" size="0.01" rgba="0.9 0.6 0.1 1"/>',
        f'<geom name="tool_rod" type="capsule" fromto="{_vec(tool_start)} {_vec(tip_center)}" size="0.012" '
        'class="visual" rgba="0.75 0.75 0.78 1"/>',
        tip_geom,
        f'<site name="{TCP_SITE}" pos="{_vec(tcp.pos)}" quat="{_quat(tcp.rot)}" size="0.004"/>',
        "</body>",
    ]
    closing = ["</body>"] * (robot.dof + 1)
    return "\n".join(open_tags + tool + closing)


def _inverse(pose: Pose) -> Pose:
    rot = np.asarray(pose.rot).T
    return Pose(rot, -rot @ np.asarray(pose.pos))


def robot_actuators(robot: RobotParams) -> str:
    """One actuator per joint.

    * :class:`DCMotorDrive` → a native ``<dcmotor>``: ``ctrl`` is the armature voltage ku·Ũ [V] and ``act`` the
      armature current [A]; rotor inertia and viscous friction are motor-side (MuJoCo reflects them by gear²);
      joint Coulomb friction ri·Mdf is the joint's ``frictionloss``.
    * :class:`PositionServo` → a position servo whose setpoint is MuJoCo's activation: ``act`` is the joint
      setpoint [rad], ``ctrl`` its rate [rad/s] (``dyntype="integrator"``, applied early: the force of a physics
      step uses the setpoint at its end), force ``kp (act − q) − kv q'`` with the torque limit; the reflected
      motor inertia is the joint's ``armature``. The industrial controller's linear interpolation of a target over
      a link period is then one ``mj_step(m, d, n)`` with a constant ``ctrl`` (:class:`fpgym.plant.irb140.
      Irb140Plant`), instead of a Python loop writing n setpoints.
    """
    rows = []
    for joint, d in zip(robot.joints, robot.drives):
        if isinstance(d, PositionServo):
            lo, hi = joint.limits_rad
            rows.append(
                f'<general name="servo_{joint.name}" joint="{joint.name}" dyntype="integrator" actearly="true" '
                f'actlimited="true" actrange="{lo:.17g} {hi:.17g}" gaintype="fixed" gainprm="{d.kp:.17g}" '
                f'biastype="affine" biasprm="0 {-d.kp:.17g} {-d.kv:.17g}" '
                f'forcelimited="true" forcerange="{-d.effort_max:.17g} {d.effort_max:.17g}"/>'
            )
            continue
        assert isinstance(d, DCMotorDrive)
        rows.append(
            f'<dcmotor name="motor_{joint.name}" joint="{joint.name}" gear="{d.gear:.17g}" '
            f'motorconst="{d.torque_const:.17g} {d.back_emf_const:.17g}" resistance="{d.resistance:.17g}" '
            f'inductance="{d.inductance:.17g} 0" armature="{d.rotor_inertia:.17g}" damping="{d.viscous:.17g}" '
            f'ctrllimited="true" ctrlrange="{-d.voltage_max:.17g} {d.voltage_max:.17g}"/>'
        )
    return "\n".join(rows)
