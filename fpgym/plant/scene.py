"""Scene assembly: a scene template from ``envs/scenes`` + the robot's MJCF + the contact pair → MjModel."""

from __future__ import annotations

import os
from dataclasses import dataclass
from string import Template

import mujoco
import numpy as np

from fpgym.resources import scene_template
from fpgym.robots.mjcf import TOOL_TIP_GEOM, robot_actuators, robot_bodies
from fpgym.robots.model import RobotParams

WORKPIECE_GEOM = "workpiece_top"


@dataclass(frozen=True)
class ContactParams:
    """Tool–workpiece contact (an explicit MuJoCo ``<pair>``; measured choices in ``docs/plant.md``).

    The impedance starts almost at zero (``dmin`` 0.05) and reaches ``dmax`` within 50 µm of penetration: MuJoCo's
    soft contact then carries no force at zero penetration and its force grows continuously with it. With a large
    ``dmin`` (0.7, the earlier default) the contact delivered 70 % of a rigid contact's force the instant it
    activated, so a tool riding at zero penetration (joints held by their Coulomb friction) switched the whole load
    on and off between single 0.1 ms physics steps (``tests/plant/test_plant.py``: the flicker grid). Penetration at
    30–150 N: 20–35 µm.

    Friction is Coulomb from a sliding speed of ≈ 1 mm/s up (``docs/plant.md``, "Surface friction"): MuJoCo's soft
    friction creeps — below a speed proportional to the tangential time constant and inversely proportional to
    ``impratio`` it carries less than ζ·F_n. ``solreffriction`` 10× slower than ``solref`` and ``impratio`` 10 put
    that speed at ≈ 0.7 mm/s at 100 N, six times below the slowest planned polishing speed (the earlier
    ``solreffriction`` 0.05 s with ``impratio`` 1: ≈ 17 mm/s, so a polishing tool carried ≈ 1.6 N of friction
    at 2.5 mm/s instead of 12 N). A faster tangential time constant (``solreffriction`` = ``solref``) hops at
    30–100 N on fast circles.

    The values are the robot's kwargs (``solref``, ``solimp``, ``solreffriction``, ``impratio``; their defaults
    live in ``envs/*.toml``) and the task's ``friction``.

    Attributes:
        friction: dry friction ζ, set on the pair (both geoms) [-].
        solref: normal (timeconst [s], dampratio) of the soft contact.
        solimp: impedance (dmin, dmax, width [m]).
        solreffriction: tangential (timeconst [s], dampratio).
        impratio: MuJoCo's ratio of frictional to normal constraint impedance (elliptic cone; a scene-wide
            option — the tool's contacts are the scene's only ones) [-].
    """

    friction: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float]
    solreffriction: tuple[float, float]
    impratio: float

    def pair_xml(self) -> str:
        """The ``<pair>`` element."""
        f = self.friction
        return (
            f'<pair name="tool_workpiece" geom1="{TOOL_TIP_GEOM}" geom2="{WORKPIECE_GEOM}" condim="3" '
            f'friction="{f:.17g} {f:.17g} 0.005 0.0001 0.0001" solref="{self.solref[0]:.17g} {self.solref[1]:.17g}" '
            f'solimp="{" ".join(f"{x:.17g}" for x in self.solimp)}" '
            f'solreffriction="{self.solreffriction[0]:.17g} {self.solreffriction[1]:.17g}"/>'
        )


def build_scene_xml(
    robot: RobotParams,
    *,
    scene: str | os.PathLike[str],
    timestep: float,
    surface_z_m: float,
    workpiece_center_xy: tuple[float, float],
    workpiece_half_xy: tuple[float, float] = (0.2, 0.25),
    contact: ContactParams | None,
    impratio: float,
    workpiece_thickness_m: float | None = None,
    substeps: int = 1,
    task: str = "",
    required: tuple[str, ...] = (),
    **extra: str,
) -> str:
    """MJCF text of the full scene.

    Args:
        robot: the robot parameter set.
        scene: a template name in ``envs/scenes``, or a path object (:func:`fpgym.resources.scene_template`).
        timestep: physics step [s].
        surface_z_m: height of the workpiece's top face [m].
        workpiece_center_xy: workpiece centre in the horizontal plane [m].
        workpiece_half_xy: half sizes of the workpiece's top face [m].
        contact: tool–workpiece contact, or ``None`` for no collision (position-only mode).
        impratio: MuJoCo's ``<option impratio>`` (the contact's, when there is one).
        workpiece_thickness_m: a plate of this thickness with its top at ``surface_z_m`` (default: a block from
            the floor); the placeholders ``stand_pos``/``stand_half`` then describe the block under it.
        substeps: physics steps per control period (the samples of the contact-force history).
        task: the task the scene is built for, as its messages name it (e.g. ``"the task 'polish'"``).
        required: the placeholders the template must have: where the task's workpiece goes (``hole``,
            ``contact_pair``, ...).
        extra: further template placeholders (e.g. ``stiffness``, ``damping``).

    Raises:
        ValueError: the template has a placeholder that neither this function nor ``extra`` fills, or lacks one of
            ``required``: a scene of another task (``scene="puma_insert.xml"`` for polishing has ``$hole``; the
            polishing scene has no ``$hole`` for insertion), named with the placeholders.
    """
    half_z = surface_z_m / 2 if workpiece_thickness_m is None else workpiece_thickness_m / 2
    cx, cy = workpiece_center_xy
    mount_z = float(robot.mount.pos[2])
    values = dict(
        timestep=f"{timestep:.17g}",
        pedestal_half=f"{max(mount_z / 2, 1e-3):.17g}",
        closeup_pos=f"{cx + 0.3:.6g} {cy - 0.4:.6g} {surface_z_m + 0.12:.6g}",
        surface_z=f"{surface_z_m:.6g}",
        workpiece_pos=f"{cx:.17g} {cy:.17g} {surface_z_m - half_z:.17g}",
        stand_pos=f"{cx:.17g} {cy:.17g} {(surface_z_m - 2 * half_z - 0.03) / 2:.17g}",
        stand_half=f"{0.8 * workpiece_half_xy[0]:.17g} {0.8 * workpiece_half_xy[1]:.17g} "
        f"{max((surface_z_m - 2 * half_z - 0.03) / 2, 1e-3):.17g}",
        workpiece_half=f"{workpiece_half_xy[0]:.17g} {workpiece_half_xy[1]:.17g} {half_z:.17g}",
        workpiece_top_z=f"{half_z:.17g}",
        substeps=str(int(substeps)),
        impratio=f"{(contact.impratio if contact is not None else impratio):.17g}",
        robot=robot_bodies(robot),
        contact_pair=contact.pair_xml() if contact is not None else "",
        actuators=robot_actuators(robot),
        **extra,
    )
    template = Template(scene_template(scene))
    found = placeholders_of(template)
    unfilled, absent = sorted(found - set(values)), sorted(set(required) - found)
    if unfilled or absent:
        label = os.fspath(scene) if isinstance(scene, os.PathLike) else scene
        what = task or "this task"
        why = (
            f"it has the placeholders {', '.join('$' + m for m in unfilled)}, which {what} does not fill"
            if unfilled
            else f"it has no {', '.join('$' + m for m in absent)}, which {what} fills"
        )
        raise ValueError(f'scene {label!r} does not fit {what}: {why} (its own scene: scene="")')
    return template.substitute(values)


def workpiece_placeholders(placeholders: dict[str, str] | None, hole: bool, contact: bool) -> tuple[str, ...]:
    """The placeholders a scene must have for a task's workpiece (:func:`build_scene_xml`'s ``required``): the task's
    own (``crown_pos``, ...), a hole's (``hole``, ``hole_pairs``), else the tool's contact pair when it touches."""
    return (
        *(placeholders or {}),
        *(("hole", "hole_pairs") if hole else ()),
        *(("contact_pair",) if contact and not hole else ()),
    )


def placeholders_of(template: Template) -> set[str]:
    """The names of a template's ``$name`` / ``${name}`` placeholders."""
    return {
        m.group("named") or m.group("braced")
        for m in template.pattern.finditer(template.template)
        if m.group("named") or m.group("braced")
    }


def robot_only_xml(robot: RobotParams, timestep: float = 1e-3) -> str:
    """MJCF of the robot alone (no workpiece, no contact), e.g. to check it against its Pinocchio model."""
    return f"""<mujoco model="{robot.name}"><compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.17g}" integrator="implicitfast"/>
  <default><default class="visual"><geom contype="0" conaffinity="0" group="1"/></default></default>
  <worldbody>{robot_bodies(robot)}</worldbody>
  <actuator>{robot_actuators(robot)}</actuator>
</mujoco>"""


class SceneCompileError(ValueError):
    """The scene's MJCF did not compile (MuJoCo's message, on one line)."""


def compile_scene(xml: str) -> mujoco.MjModel:
    """Compiles MJCF text.

    Raises:
        SceneCompileError: MuJoCo's message, on one line.
    """
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:  # mujoco raises ValueError with the compiler message
        message = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
        raise SceneCompileError(f"the scene failed to compile: {message}") from exc


def gravity_holding_current(model: mujoco.MjModel, data: mujoco.MjData, robot: RobotParams) -> np.ndarray:
    """Armature currents that hold the current pose against gravity (joint torque = ri·km·I) [A]."""
    mujoco.mj_forward(model, data)
    gain = np.array([d.gear * d.torque_const for d in robot.drives])
    return data.qfrc_bias[: robot.dof] / gain
