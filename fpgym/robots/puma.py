"""PUMA 560 parameter sets, each number with its provenance.

Two sets, chosen by the env kwarg ``robot=``:

* ``"paper"`` — the arm of Filaretov & Zuev (2013) [FZ], §6 "PUMA simulation" (decoded as described in
  ``docs/robots.md``, "PUMA: the paper's arm"): l1 = 0.2, l2 = 0.5, l3 = 0.4, lt = 0.08 m; m2 = 3.5, m3 = 3,
  mt = 0.5 kg; m1 decoded as 5.83 kg (the garble also admits 35.8 kg; m1 enters the dynamics only through link 1's
  inertia about the vertical axis 1, see below). The paper gives no mass distribution, no wrist and no DH offsets;
  the assumptions added here are marked ``[assumption]``.
* ``"puma560"`` — the standard PUMA 560 kinematics (standard DH) and Armstrong–Khatib–Burdick dynamics as
  tabulated in Corke's Robotics Toolbox (``Puma560`` / ``mdl_puma560``; Corke & Armstrong-Hélouvry, ICRA 1994).
  Two published inertias are not physically consistent and are fixed identically for MuJoCo and Pinocchio
  (they are built from these very objects):

  - link 1: m = 0 and I = diag(0, 0.35, 0) — MuJoCo rejects a moving body with zero mass, and a single non-zero
    principal moment violates the triangle inequality. Fix: m1 = 1 kg placed at the origin of DH frame 1, which
    lies ON joint axis 1 (it changes no joint torque), and Ixx = Izz = Iyy/2 = 0.175 kg·m² (a thin disc about
    axis 1; Iyy = 0.35 about the joint axis is kept).
  - link 3: I = diag(0.066, 0.086, 0.0125) violates Ixx + Izz ≥ Iyy (0.0785 < 0.086). Fix: the smallest single
    change, Iyy := Ixx + Izz = 0.0785 kg·m² (a planar body about y).

Both sets use the paper's DC-motor drives on every joint (``docs/torque_split.md``, "Parameters and printed
gains") and the paper's tool (lt, mt), so the torque-split controller's gains apply to both. Sources and
assumptions of both sets are collected in ``docs/robots.md``.
"""

from __future__ import annotations

import numpy as np

from fpgym.robots.model import (
    DCMotorDrive,
    Inertial,
    Pose,
    RobotParams,
    joints_from_modified_dh,
    joints_from_standard_dh,
)

JOINT_NAMES = [f"joint{i}" for i in range(1, 7)]

# [FZ] eq. (10), §6 (docs/torque_split.md, "Drive model" and "Parameters and printed gains"): identical for all
# six joints.
PAPER_DRIVE = DCMotorDrive(
    rotor_inertia=1e-4,  # J [kg·m²], motor side [FZ §6, D]
    gear=100.0,  # ri [FZ §6, C]
    amp_gain=100.0,  # ku [FZ §6, C]
    inductance=0.004,  # L [H] [FZ §6, C]
    resistance=0.4,  # R [Ω] [FZ §6, C]
    torque_const=0.02,  # km [N·m/A] [FZ §6, C]
    back_emf_const=0.02,  # kc [V·s/rad] [FZ §6, C]
    coulomb=0.06,  # Mdf [N·m], Mdf·sign(ω), motor side [FZ §6, C]
    viscous=0.005,  # kv [N·m·s/rad], motor side [FZ §6, C]
    u_max=1.0,  # [assumption] action ±1 ↔ Ũ = ±1 V ↔ ±100 V armature (stall 250 A, 500 N·m at the joint)
)

# The paper's tool [FZ §6, D]: lt = 0.08 m along z6, mt = 0.5 kg.
TOOL_LENGTH_M = 0.08
TOOL_MASS_KG = 0.5
TOOL_TIP_RADIUS_M = 0.01  # [assumption] rounded (spherical) tip
TOOL_ROD_RADIUS_M = 0.015  # [assumption] the tool is a uniform rod of this radius
_TOOL = Inertial.solid_cylinder(TOOL_MASS_KG, TOOL_ROD_RADIUS_M, TOOL_LENGTH_M, 2, [0.0, 0.0, TOOL_LENGTH_M / 2])


PEG_RADIUS_M = 0.01  # [assumption] the insertion task's peg: Ø 20 mm ...
PEG_HALF_LENGTH_M = 0.03  # ... 60 mm long, at the end of the paper's 0.08 m tool (its flat end is the TCP)


def _with_paper_drives_and_tool(
    name: str,
    joints: tuple,
    dh_frame6: Pose,
    *,
    mount: Pose,
    provenance: tuple[str, ...],
    ik_seed: tuple[float, ...],
    peg: bool = False,
) -> RobotParams:
    """A PUMA parameter set with the paper's drives on every joint and its tool along z of DH frame 6 (ending
    in a spherical tip, or with ``peg`` in a cylindrical peg)."""
    return RobotParams(
        name=f"{name}_peg" if peg else name,
        joints=joints,
        drives=(PAPER_DRIVE,) * len(joints),
        mount=mount,
        tool=dh_frame6 * Pose(pos=np.array([0.0, 0.0, TOOL_LENGTH_M])),
        tool_radius_m=PEG_RADIUS_M if peg else TOOL_TIP_RADIUS_M,
        tool_mass=_TOOL.transformed(dh_frame6),
        provenance=provenance,
        ik_seed=ik_seed,
        peg_half_length_m=PEG_HALF_LENGTH_M if peg else 0.0,
    )


def paper(peg: bool = False) -> RobotParams:
    """The arm of [FZ]'s PUMA simulation, completed with stated assumptions (module docstring)."""
    l1, l2, l3 = 0.2, 0.5, 0.4  # [m] [FZ §6, D]; lt = TOOL_LENGTH_M
    # Modified DH (Craig) [assumption] (docs/robots.md, "PUMA: the paper's arm"; the convention of recursion (23),
    # docs/torque_split.md, "Desired joint torques"): d1 = l1, a2 = l2, d4 = l3, spherical wrist.
    # Rows (α_{i-1}, a_{i-1}, d_i).
    table = [
        (0.0, 0.0, l1),
        (-np.pi / 2, 0.0, 0.0),
        (0.0, l2, 0.0),
        (-np.pi / 2, 0.0, l3),
        (np.pi / 2, 0.0, 0.0),
        (-np.pi / 2, 0.0, 0.0),
    ]
    links = [
        # m1 = 5.83 kg [FZ §6, G]; [assumption] a solid column r = 0.08 m from the base to frame 1 (on axis 1).
        Inertial.solid_cylinder(5.83, 0.08, l1, 2, [0.0, 0.0, -l1 / 2]),
        # m2 = 3.5 kg [FZ §6, D]; [assumption] uniform rod r = 0.04 m along x2 from joint 2 to joint 3.
        Inertial.solid_cylinder(3.5, 0.04, l2, 0, [l2 / 2, 0.0, 0.0]),
        # m3 = 3 kg [FZ §6, D]; [assumption] uniform rod r = 0.035 m along y3 from joint 3 to the wrist centre.
        Inertial.solid_cylinder(3.0, 0.035, l3, 1, [0.0, l3 / 2, 0.0]),
        # [assumption] wrist not given by [FZ]: two small solid spheres at the wrist centre and a flange disc.
        Inertial.solid_sphere(0.3, 0.04, [0.0, 0.0, 0.0]),
        Inertial.solid_sphere(0.2, 0.035, [0.0, 0.0, 0.0]),
        Inertial.solid_cylinder(0.05, 0.03, 0.01, 2, [0.0, 0.0, 0.005]),
    ]
    limits = [(-np.pi, np.pi)] * 6  # [assumption] not given by [FZ]
    joints, frames = joints_from_modified_dh(table, links, limits, JOINT_NAMES)
    return _with_paper_drives_and_tool(
        "paper",
        joints,
        frames[-1],
        mount=Pose(pos=np.array([0.0, 0.0, 0.5])),  # [assumption] 0.5 m pedestal: shoulder at 0.7 m
        provenance=(
            "Filaretov & Zuev 2013 §6 (docs/robots.md): l1 0.2, l2 0.5, l3 0.4, lt 0.08 m; m1 5.83 (decoded), m2 3.5, "
            "m3 3, mt 0.5 kg; drives eq. (10) values",
            "assumed: modified DH d1=l1, a2=l2, d4=l3, spherical wrist (docs/robots.md); uniform rods/cylinders; "
            "wrist 0.3 + 0.2 kg spheres and a 0.05 kg flange; joint ranges ±180°; 0.5 m pedestal",
        ),
        ik_seed=(0.0, -0.1, -0.29, 0.0, 0.39, 0.0),  # elbow up over the workpiece (found by IK search)
        peg=peg,
    )


def puma560(peg: bool = False) -> RobotParams:
    """PUMA 560: Corke's standard-DH table with Armstrong–Khatib–Burdick dynamics (two inertias fixed)."""
    deg = np.pi / 180
    inch = 0.0254
    # Standard DH rows (d_i, a_i, α_i) [Corke RTB Puma560; Corke & Armstrong-Hélouvry 1994].
    table = [
        (26.45 * inch, 0.0, np.pi / 2),  # d1 = 26.45 in = 0.67183 m: mounting surface to shoulder axis [Corke RTB]
        (0.0, 0.4318, 0.0),
        (0.15005, 0.0203, -np.pi / 2),
        (0.4318, 0.0, np.pi / 2),
        (0.0, 0.0, -np.pi / 2),
        (0.0, 0.0, 0.0),
    ]
    links = [
        # [Corke] m1 = 0, I = [0, 0.35, 0]: fixed (module docstring) to m1 = 1 kg on axis 1, Ixx = Izz = 0.175.
        Inertial.from_corke(1.0, [0, 0, 0], [0.175, 0.35, 0.175, 0, 0, 0]),
        Inertial.from_corke(17.4, [-0.3638, 0.006, 0.2275], [0.13, 0.524, 0.539, 0, 0, 0]),  # [Corke]
        # [Corke] I = [0.066, 0.086, 0.0125]: fixed Iyy := Ixx + Izz = 0.0785 (module docstring).
        Inertial.from_corke(4.8, [-0.0203, -0.0141, 0.070], [0.066, 0.0785, 0.0125, 0, 0, 0]),
        Inertial.from_corke(0.82, [0, 0.019, 0], [1.8e-3, 1.3e-3, 1.8e-3, 0, 0, 0]),  # [Corke]
        Inertial.from_corke(0.34, [0, 0, 0], [0.3e-3, 0.4e-3, 0.3e-3, 0, 0, 0]),  # [Corke]
        Inertial.from_corke(0.09, [0, 0, 0.032], [0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0]),  # [Corke]
    ]
    # Joint ranges [Corke qlim; Wang & Chen 1991] [deg].
    limits = [
        (-160 * deg, 160 * deg),
        (-45 * deg, 225 * deg),
        (-225 * deg, 45 * deg),
        (-110 * deg, 170 * deg),
        (-100 * deg, 100 * deg),
        (-266 * deg, 266 * deg),
    ]
    joints, frames = joints_from_standard_dh(table, links, limits, JOINT_NAMES)
    return _with_paper_drives_and_tool(
        "puma560",
        joints,
        frames[-1],
        mount=Pose(),
        provenance=(
            "Corke RTB Puma560 (standard DH, AKB dynamics; Corke & Armstrong-Helouvry ICRA 1994); joint ranges "
            "from Wang & Chen 1991 via Corke",
            "fixed: link 1 m 0 -> 1 kg on axis 1, Ixx=Izz=0.175; link 3 Iyy 0.086 -> 0.0785 (triangle inequality)",
            "drives and tool: Filaretov & Zuev 2013 (as the 'paper' set)",
        ),
        ik_seed=(0.23, 0.2, -2.79, 0.0, -0.55, -2.91),  # elbow up over the workpiece (found by IK search)
        peg=peg,
    )


ROBOTS = {"paper": paper, "puma560": puma560}


def make_robot(name: str, peg: bool = False) -> RobotParams:
    """Returns the named PUMA parameter set (with ``peg``: the tool ends in the insertion task's peg).

    Raises:
        ValueError: for an unknown name.
    """
    try:
        return ROBOTS[name](peg)
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; choose one of {sorted(ROBOTS)}") from None
