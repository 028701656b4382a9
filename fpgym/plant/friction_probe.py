"""A sliding-block probe of the tool–workpiece friction: does the contact carry ζ·F_n at a given sliding speed?

MuJoCo's friction is a soft constraint: below a creep speed it behaves like a stiff viscous damper and carries
less than ζ·F_n. The probe measures that curve with the scene's own contact pair (:class:`ContactParams`, the
same ``<pair>`` XML) on a point mass that stands for the arm's tool: a sphere of the tool tip's radius on slide
joints, pressed onto the workpiece with ``normal_force_n`` and dragged at a constant speed by a stiff velocity
servo. The creep speed scales with the probe's mass (MuJoCo's regulariser is relative to the inverse inertia at
the contact), so the mass is the arm's effective mass at the tool along the surface (PUMA ≈ 6 kg, IRB140 ≈
1.5–2.7 kg, at the tasks' poses). ``docs/plant.md``, "Surface friction", has the curves;
``baselines/friction_probe.py`` prints them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from fpgym.plant.scene import ContactParams


@dataclass(frozen=True)
class ProbeResult:
    """One steady slide.

    Attributes:
        speed_mps: the sliding speed [m/s].
        coulomb_fraction: the tangential contact force over ζ·F_n (1 = Coulomb) [-].
        normal_force_n: the mean normal force [N].
        normal_jitter_n: std of the normal force's step-to-step change (a hopping contact: tens of N) [N].
    """

    speed_mps: float
    coulomb_fraction: float
    normal_force_n: float
    normal_jitter_n: float


def probe_xml(contact: ContactParams, mass_kg: float, radius_m: float, timestep: float) -> str:
    """MJCF of the probe: a workpiece box and a sphere on x/y/z slide joints, ``contact``'s pair between them."""
    return f"""<mujoco model="fpgym_friction_probe">
  <option timestep="{timestep:.17g}" integrator="implicitfast" cone="elliptic" impratio="{contact.impratio:.17g}"
          gravity="0 0 0"/>
  <worldbody>
    <body name="workpiece" pos="0 0 -0.05">
      <geom name="workpiece_top" type="box" size="1 1 0.05" contype="0" conaffinity="0"/>
    </body>
    <body name="tool" pos="0 0 {radius_m:.17g}">
      <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <geom name="tool_tip" type="sphere" size="{radius_m:.17g}" mass="{mass_kg:.17g}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>{contact.pair_xml()}</contact>
  <actuator><velocity name="drag" joint="x" kv="1e6"/></actuator>
  <sensor><contact name="force" geom1="tool_tip" geom2="workpiece_top" data="force" reduce="netforce" num="1"/></sensor>
</mujoco>"""


def slide(
    contact: ContactParams,
    speed_mps: float,
    normal_force_n: float = 100.0,
    mass_kg: float = 6.0,
    radius_m: float = 0.01,
    timestep: float = 1e-4,
    duration_s: float = 0.6,
) -> ProbeResult:
    """Presses the probe with ``normal_force_n`` (ramped over 0.1 s), drags it at ``speed_mps`` from 0.15 s on,
    and averages the contact force over the second half of ``duration_s``.

    Args:
        contact: the contact pair (its friction ζ, solref, solimp, solreffriction, impratio).
        speed_mps: sliding speed [m/s], > 0.
        normal_force_n: pressing force [N], > 0.
        mass_kg: the probe's mass (the arm's effective mass at the tool, along the surface) [kg].
        radius_m: the tool tip's radius [m].
        timestep: physics step [s].
        duration_s: simulated time [s] (≥ 0.4: the drag starts at 0.15 s).
    """
    if speed_mps <= 0 or normal_force_n <= 0 or contact.friction <= 0:
        raise ValueError("the probe needs a positive speed, normal force and friction")
    model = mujoco.MjModel.from_xml_string(probe_xml(contact, mass_kg, radius_m, timestep))
    data = mujoco.MjData(model)
    tool = model.body("tool").id
    n = int(round(duration_s / timestep))
    forces = np.zeros((n, 3))
    for k in range(n):
        t = k * timestep
        data.xfrc_applied[tool, 2] = -normal_force_n * min(1.0, t / 0.1)
        data.ctrl[0] = speed_mps * min(1.0, max(0.0, (t - 0.15) / 0.05))
        mujoco.mj_step(model, data)
        forces[k] = data.sensordata[:3]
    steady = forces[n // 2 :]
    normal = np.abs(steady[:, 2])
    tangential = np.hypot(steady[:, 0], steady[:, 1])
    return ProbeResult(
        float(speed_mps),
        float(tangential.mean() / (contact.friction * normal.mean())),
        float(normal.mean()),
        float(np.diff(normal).std()),
    )


def friction_curve(contact: ContactParams, speeds_mps: Sequence[float], **probe: float) -> list[ProbeResult]:
    """:func:`slide` at each speed (``probe``: its other arguments)."""
    return [slide(contact, v, **probe) for v in speeds_mps]


def coulomb_onset(
    contact: ContactParams, low_mps: float = 1e-5, high_mps: float = 1.0, tolerance: float = 0.05, **probe: float
) -> float:
    """The lowest sliding speed from which the contact carries ζ·F_n within ``tolerance`` (bisection on a log
    scale; the fraction grows monotonically with speed) [m/s]."""
    if slide(contact, high_mps, **probe).coulomb_fraction < 1 - tolerance:
        return float("inf")
    if slide(contact, low_mps, **probe).coulomb_fraction >= 1 - tolerance:
        return low_mps
    lo, hi = np.log(low_mps), np.log(high_mps)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if slide(contact, float(np.exp(mid)), **probe).coulomb_fraction >= 1 - tolerance:
            hi = mid
        else:
            lo = mid
    return float(np.exp(hi))


def contact_of(model: mujoco.MjModel, pair: int = 0) -> ContactParams:
    """The :class:`ContactParams` a compiled scene carries on its contact ``pair`` (as randomised, if it was)."""
    return ContactParams(
        friction=float(model.pair_friction[pair, 0]),
        solref=tuple(float(x) for x in model.pair_solref[pair, :2]),  # type: ignore[arg-type]
        solimp=tuple(float(x) for x in model.pair_solimp[pair, :3]),  # type: ignore[arg-type]
        solreffriction=tuple(float(x) for x in model.pair_solreffriction[pair, :2]),  # type: ignore[arg-type]
        impratio=float(model.opt.impratio),
    )


def effective_mass_kg(model: mujoco.MjModel, data: mujoco.MjData, site: int, direction: np.ndarray) -> float:
    """The arm's effective mass at ``site`` along the world ``direction``, 1/(uᵀ J M⁻¹ Jᵀ u), with the rotors'
    reflected inertia (MuJoCo's mass matrix) [kg] — the mass the probe stands for."""
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, site)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    ju = u @ jac
    return float(1.0 / (ju @ np.linalg.solve(full, ju)))
