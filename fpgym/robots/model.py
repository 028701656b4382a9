"""Robot description data types: the ONE source both the MuJoCo and the Pinocchio models are built from.

A serial arm is a list of revolute joints. Joint ``i`` has a *joint frame* whose z axis is the joint axis;
``placement`` is that frame's pose in the previous joint frame (the base for joint 1) at zero joint angle.
Each joint carries the inertia of the link it moves, expressed in its joint frame. Denavit-Hartenberg tables
(modified/Craig or standard) are converted into this form by :func:`joints_from_modified_dh` and
:func:`joints_from_standard_dh`, so both simulators see exactly the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation matrix about x."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix about z."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Pose:
    """A rigid transform ``parentMchild``: rotation ``rot`` (3x3) and translation ``pos`` [m]."""

    rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __mul__(self, other: Pose) -> Pose:
        return Pose(self.rot @ other.rot, self.rot @ other.pos + self.pos)

    def act(self, point: np.ndarray) -> np.ndarray:
        """Maps a point from the child frame into the parent frame."""
        return self.rot @ np.asarray(point, dtype=float) + self.pos


@dataclass(frozen=True)
class Inertial:
    """Rigid-body inertia: ``mass`` [kg], centre of mass ``com`` [m] and the 3x3 inertia tensor about the
    centre of mass ``inertia`` [kg·m²], all in the frame the inertial is attached to."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @staticmethod
    def from_corke(mass: float, com: list[float], i6: list[float]) -> Inertial:
        """Builds from Corke's toolbox layout ``I = [Ixx, Iyy, Izz, Ixy, Iyz, Ixz]`` (about the COM)."""
        ixx, iyy, izz, ixy, iyz, ixz = i6
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
        return Inertial(float(mass), np.asarray(com, dtype=float), tensor)

    @staticmethod
    def solid_cylinder(mass: float, radius: float, length: float, axis: int, com: list[float]) -> Inertial:
        """Uniform solid cylinder (or rod of finite thickness) whose axis is the frame axis ``axis``."""
        axial = 0.5 * mass * radius**2
        transverse = mass * (3.0 * radius**2 + length**2) / 12.0
        diag = np.full(3, transverse)
        diag[axis] = axial
        return Inertial(float(mass), np.asarray(com, dtype=float), np.diag(diag))

    @staticmethod
    def solid_sphere(mass: float, radius: float, com: list[float]) -> Inertial:
        """Uniform solid sphere."""
        return Inertial(float(mass), np.asarray(com, dtype=float), np.eye(3) * 0.4 * mass * radius**2)

    def transformed(self, pose: Pose) -> Inertial:
        """The same body expressed in the parent frame of ``pose`` (``pose`` maps this frame → parent)."""
        return Inertial(self.mass, pose.act(self.com), pose.rot @ self.inertia @ pose.rot.T)

    def __add__(self, other: Inertial) -> Inertial:
        """Rigidly joins two bodies expressed in the same frame (parallel-axis theorem)."""
        mass = self.mass + other.mass
        com = (self.mass * self.com + other.mass * other.com) / mass
        total = np.zeros((3, 3))
        for body in (self, other):
            d = body.com - com
            total += body.inertia + body.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return Inertial(mass, com, total)

    def principal_moments(self) -> np.ndarray:
        """Eigenvalues of the inertia tensor about the COM [kg·m²]."""
        return np.linalg.eigvalsh(0.5 * (self.inertia + self.inertia.T))

    def is_physical(self, tol: float = 1e-12) -> bool:
        """True when mass > 0 and the principal moments obey the triangle inequality."""
        a, b, c = self.principal_moments()
        return self.mass > 0 and a > -tol and a + b >= c - tol


@dataclass(frozen=True)
class DCMotorDrive:
    """A DC-motor drive with gearbox, as in Filaretov & Zuev (2013) eq. (10); all motor-side quantities.

    Attributes:
        rotor_inertia: J, inertia reduced to the motor shaft [kg·m²].
        gear: ri, gear ratio (motor speed = ri · joint speed) [-].
        amp_gain: ku, power-amplifier gain: armature voltage = ku · Ũ [V/V].
        inductance: L, armature inductance [H].
        resistance: R, armature resistance [Ω].
        torque_const: km, torque constant [N·m/A].
        back_emf_const: kc, back-EMF constant [V·s/rad].
        coulomb: Mdf, Coulomb friction torque on the motor shaft, Mdf·sign(ω) [N·m].
        viscous: kv, viscous friction on the motor shaft [N·m·s/rad].
        u_max: the amplifier-input signal Ũ that the normalised action ±1 maps to [V].
    """

    rotor_inertia: float
    gear: float
    amp_gain: float
    inductance: float
    resistance: float
    torque_const: float
    back_emf_const: float
    coulomb: float
    viscous: float
    u_max: float

    @property
    def electrical_time_constant_s(self) -> float:
        """L / R [s]."""
        return self.inductance / self.resistance

    @property
    def joint_armature(self) -> float:
        """Rotor inertia reflected to the joint, ri² J [kg·m²]."""
        return self.gear**2 * self.rotor_inertia

    @property
    def joint_damping(self) -> float:
        """Viscous friction reflected to the joint, ri² kv [N·m·s/rad]."""
        return self.gear**2 * self.viscous

    @property
    def joint_coulomb(self) -> float:
        """Coulomb friction reflected to the joint, ri Mdf [N·m]."""
        return self.gear * self.coulomb

    @property
    def voltage_max(self) -> float:
        """Armature voltage at Ũ = u_max, ku·u_max [V]."""
        return self.amp_gain * self.u_max


@dataclass(frozen=True)
class PositionServo:
    """A stiff joint position servo behind an industrial controller (the IRC5's inner loop), joint side.

    Attributes:
        kp: stiffness [N·m/rad].
        kv: damping [N·m·s/rad].
        armature: reflected motor inertia [kg·m²].
        max_speed: maximum joint speed [rad/s] (targets are rate-limited to it).
        effort_max: torque limit [N·m].
    """

    kp: float
    kv: float
    armature: float
    max_speed: float
    effort_max: float

    @property
    def joint_armature(self) -> float:
        """Reflected motor inertia [kg·m²]."""
        return self.armature

    @property
    def joint_damping(self) -> float:
        """Passive viscous friction [N·m·s/rad] (none: the servo's kv is the damping)."""
        return 0.0

    @property
    def joint_coulomb(self) -> float:
        """Coulomb friction [N·m] (none modelled)."""
        return 0.0


@dataclass(frozen=True)
class Joint:
    """One revolute joint and the link it moves.

    Attributes:
        name: joint name (the MuJoCo joint, the Pinocchio joint).
        placement: joint frame in the previous joint frame (base frame for joint 1) at q = 0.
        link: inertia of the moved link, in this joint frame.
        limits_rad: (lower, upper) joint range [rad].
        visual_to: end of the link drawn as a capsule from this frame's origin, in this frame [m]
            (the next joint's origin; purely visual).
    """

    name: str
    placement: Pose
    link: Inertial
    limits_rad: tuple[float, float]
    visual_to: np.ndarray


@dataclass(frozen=True)
class RobotParams:
    """A serial arm with its drives and tool, from one table.

    Attributes:
        name: parameter-set name (the ``robot=`` kwarg).
        joints: the joints, base to tip.
        drives: one drive per joint.
        mount: base frame in the world (a pedestal) [m].
        tool: the tool point (TCP) in the last joint frame; its z axis is the tool axis.
        tool_radius_m: radius of the rounded tool tip; the TCP is the lowest point of the tip sphere.
        tool_mass: the tool as an inertial in the last joint frame. MuJoCo gives it a body of its own behind
            the wrist force/torque site; Pinocchio adds it to the last link.
        provenance: one line per source/assumption, shown in docs and the README.
        ik_seed: a configuration near the work pose (elbow up, wrist away from its singularity) [rad].
        flange: the last DH frame (the mounting flange, where the wrist force/torque sensor sits) in the last
            joint frame.
        peg_half_length_m: 0 for the rounded (spherical) tool tip; otherwise the tool ends in a cylindrical peg
            of radius ``tool_radius_m`` and this half length, whose flat end's centre is the TCP.
    """

    name: str
    joints: tuple[Joint, ...]
    drives: tuple[DCMotorDrive, ...] | tuple[PositionServo, ...]
    mount: Pose
    tool: Pose
    tool_radius_m: float
    tool_mass: Inertial
    provenance: tuple[str, ...]
    ik_seed: tuple[float, ...]
    flange: Pose = field(default_factory=Pose)
    peg_half_length_m: float = 0.0

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def with_drives(self, drives: tuple[DCMotorDrive, ...]) -> RobotParams:
        """A copy with other drives (e.g. for a controller model that differs from the plant)."""
        return replace(self, drives=drives)


def joints_from_modified_dh(
    table: list[tuple[float, float, float]],
    links: list[Inertial],
    limits: list[tuple[float, float]],
    names: list[str],
) -> tuple[tuple[Joint, ...], list[Pose]]:
    """Modified (Craig) DH: ``i-1 T i = RotX(α_{i-1}) TransX(a_{i-1}) RotZ(θ_i) TransZ(d_i)``.

    Args:
        table: rows ``(α_{i-1} [rad], a_{i-1} [m], d_i [m])``.
        links: link inertias in Craig's frame i (which is the joint frame).
        limits: joint ranges [rad].
        names: joint names.

    Returns:
        The joints and, for each, the DH frame i in the joint frame (identity for modified DH).
    """
    joints = []
    for k, ((alpha, a, d), link, lim, name) in enumerate(zip(table, links, limits, names)):
        placement = Pose(rot_x(alpha), np.array([a, -np.sin(alpha) * d, np.cos(alpha) * d]))
        nxt = table[k + 1] if k + 1 < len(table) else (0.0, 0.0, 0.0)
        visual_to = np.array([nxt[1], -np.sin(nxt[0]) * nxt[2], np.cos(nxt[0]) * nxt[2]])
        joints.append(Joint(name, placement, link, lim, visual_to))
    return tuple(joints), [Pose() for _ in joints]


def joints_from_standard_dh(
    table: list[tuple[float, float, float]],
    links: list[Inertial],
    limits: list[tuple[float, float]],
    names: list[str],
    base_offset: Pose | None = None,
    offsets: list[float] | None = None,
) -> tuple[tuple[Joint, ...], list[Pose]]:
    """Standard DH: ``i-1 T i = RotZ(θ_i) TransZ(d_i) TransX(a_i) RotX(α_i)``, ``θ_i = q_i + offset_i``.

    Joint i turns about z_{i-1}; link i's inertia is given in DH frame i, which sits at the distal end. The
    joint frame of joint i is frame i-1 rotated by θ_i, so link i is re-expressed there with
    ``S_i = TransZ(d_i) TransX(a_i) RotX(α_i)``, and joint i+1 is placed at ``S_i`` in joint frame i.

    Args:
        table: rows ``(d_i [m], a_i [m], α_i [rad])``.
        links: link inertias in DH frame i (Corke's convention).
        limits: joint ranges [rad].
        names: joint names.
        base_offset: optional transform of frame 0 in the base.
        offsets: joint-angle offsets θ_i − q_i [rad] (the manufacturer's zero pose), folded into the placements.

    Returns:
        The joints and, for each, DH frame i in its joint frame (``S_i``).
    """
    segments = [Pose(rot_x(alpha), np.array([a, 0.0, d])) for d, a, alpha in table]
    # TransZ(d) TransX(a) RotX(α): translation (a, 0, d), rotation RotX(α).
    joints, frames = [], []
    prev = base_offset if base_offset is not None else Pose()
    for k, (seg, link, lim, name) in enumerate(zip(segments, links, limits, names)):
        theta0 = 0.0 if offsets is None else offsets[k]
        placement = prev * Pose(rot_z(theta0), np.zeros(3))
        joints.append(Joint(name, placement, link.transformed(seg), lim, seg.pos.copy()))
        frames.append(seg)
        prev = seg
    return tuple(joints), frames
