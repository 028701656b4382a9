"""The PUMA's friction calibration: a short free-space excitation of the drives and the least-squares fit of each
joint's Coulomb and viscous friction (:func:`fpgym.controllers.momentum_observer.fit_friction`) — the run a control
engineer makes on the robot in hand before a job without a force sensor (``docs/observer.md``).

The excitation goes through the env's own action interface (normalised armature voltages) and reads only the
measured signals of the observation: joint angles, motor speeds and armature currents. A joint-space PD loop with
the nominal model's gravity (in voltages, through the drives' nominal R, km, kc) first lifts the tool
:data:`LIFT_M` clear of the start (the surface, or the hole's mouth), then sweeps every joint together at
:data:`SWEEP_SPEEDS` forward and back over the same ±:data:`SWEEP_RAD` (so that position-dependent model errors
such as gravity meet both signs of the friction). The fit uses the constant-speed stretches.

Since the plant's friction is drawn per episode, :func:`calibrate_episode` runs the excitation on a copy of the
env at its reset state (the pickled env: the same plant, the same draws; nothing of it is read but its
observations) — a simulated episode cannot be rewound, a real robot is calibrated before its job.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pinocchio as pin

from fpgym.controllers.momentum_observer import FrictionFit, fit_friction
from fpgym.experts.common import env_with
from fpgym.robots.kinematics import LWA
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

LIFT_M = 0.06
"""How far the excitation lifts the tool off its start before the sweeps [m] (ours: clear of a 5 mm higher
surface with ±0.03 rad sweeps of the shoulder and elbow at ≈ 0.6 m reach)."""
LIFT_S = 0.4
"""Duration of the lift [s] (ours)."""
SWEEP_RAD = 0.03
"""Half stroke of every joint's sweep [rad] (ours)."""
SWEEP_SPEEDS = (0.08, 0.16, 0.32)
"""Joint speeds of the sweeps [rad/s] (ours: from above MuJoCo's friction-loss creep to ≈ 16 N·m of viscous torque on
[FZ]'s drives, so that the Coulomb intercept and the viscous slope separate)."""
BLEND_S = 0.04
"""Width of the moving average that rounds the sweep's corners [s]; the fit leaves 2× this out around them."""
PD_GAINS = (3000.0, 120.0)
"""The excitation loop's joint stiffness [N·m/rad] and damping [N·m·s/rad] (ours: 25–55 rad/s on the joints'
inertia of 1–4 kg·m² with the reflected rotors, inside the drives' 100 rad/s electrical bandwidth)."""


@dataclass(frozen=True)
class Record:
    """What an excitation measured, per control step (joint side).

    Attributes:
        q: joint angles [rad].
        qd: joint speeds ω/ri [rad/s].
        qdd: joint accelerations (backward differences of qd) [rad/s²].
        tau_m: motor torques ri·km·I [N·m].
        steady: the samples on a constant-speed stretch of the plan.
        touching_steps: the steps with a tool contact force (the env's ``info["force_n"]`` > 0; ground truth for
            the tests, which hold it at 0: the excitation is free space).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau_m: np.ndarray
    steady: np.ndarray
    touching_steps: int


def excitation_plan(
    q0: np.ndarray, lift_dq: np.ndarray, dt: float, speeds: tuple[float, ...] = SWEEP_SPEEDS
) -> tuple[np.ndarray, np.ndarray]:
    """The excitation's joint positions per step from ``q0`` and which steps are on a constant-speed stretch.

    Lift to ``q0 + lift_dq`` in :data:`LIFT_S`, then for every speed of ``speeds`` [rad/s] a stroke from −
    to + :data:`SWEEP_RAD` and back about the lifted pose (all joints together), corners rounded by a moving
    average of :data:`BLEND_S`."""
    n_blend = max(1, int(round(BLEND_S / dt)))
    lift = np.linspace(0.0, 1.0, int(round(LIFT_S / dt)))
    lift = 0.5 - 0.5 * np.cos(np.pi * lift)  # smooth start and stop
    segments = [q0 + lift[:, None] * lift_dq]
    top = q0 + lift_dq
    offsets, steady = [np.zeros(len(lift))], [np.zeros(len(lift), dtype=bool)]
    current = 0.0
    for v in speeds:
        for target in (-SWEEP_RAD, SWEEP_RAD, -SWEEP_RAD) if current == 0.0 else (SWEEP_RAD, -SWEEP_RAD):
            n = max(2, int(round(abs(target - current) / (v * dt))))
            offsets.append(np.linspace(current, target, n + 1)[1:])
            flags = np.ones(n, dtype=bool)
            flags[: 2 * n_blend] = flags[-2 * n_blend :] = False
            # the first stroke (from the middle) is half a stroke: keep it out of the fit
            steady.append(flags if target != -SWEEP_RAD or current != 0.0 else np.zeros(n, dtype=bool))
            current = target
    back = int(round(abs(current) / (speeds[0] * dt)))
    offsets.append(np.linspace(current, 0.0, back + 1)[1:])
    steady.append(np.zeros(back, dtype=bool))
    offsets.append(np.zeros(n_blend * 4))
    steady.append(np.zeros(n_blend * 4, dtype=bool))
    off = np.concatenate(offsets)
    kernel = np.ones(n_blend) / n_blend
    padded = np.concatenate([np.full(n_blend, off[0]), off, np.full(n_blend, off[-1])])
    smooth = np.convolve(np.convolve(padded, kernel, "same"), kernel, "same")[n_blend:-n_blend]
    sweep = top + smooth[len(lift) :, None] * np.ones(len(q0))
    plan = np.vstack([segments[0], sweep])
    return plan, np.concatenate(steady)


def lift_offset(model: pin.Model, q0: np.ndarray, height_m: float) -> np.ndarray:
    """The joint offset that raises the tool point ``height_m`` straight up at ``q0`` (its orientation kept):
    ``J⁻¹·(0, 0, h, 0, 0, 0)`` of the model's world-aligned Jacobian [rad]."""
    data = model.createData()
    jac = pin.computeFrameJacobian(model, data, q0, model.getFrameId(TOOL_FRAME), LWA)
    return np.linalg.solve(jac, np.array([0.0, 0.0, height_m, 0.0, 0.0, 0.0]))


def excite(env: gym.Env, obs: np.ndarray, speeds: tuple[float, ...] = SWEEP_SPEEDS) -> Record:
    """Runs the excitation (:func:`excitation_plan` at ``speeds`` [rad/s]) on a PUMA env from its current state
    (observation ``obs``, the arm at rest), through its action interface; returns the measured record. Stops early
    if the env's episode ends."""
    base = env_with(env, "drives")
    robot, dt, lay = base.robot, base.control_dt, base.obs_layout
    model = build_pinocchio(robot)
    data = model.createData()
    drives = robot.drives
    gear = np.array([d.gear for d in drives])
    km, kc, res = (np.array([getattr(d, a) for d in drives]) for a in ("torque_const", "back_emf_const", "resistance"))
    volt_max = np.array([d.voltage_max for d in drives])
    coulomb, viscous = np.array([d.joint_coulomb for d in drives]), np.array([d.joint_damping for d in drives])
    q0 = obs[lay["q"]].copy()
    plan, steady = excitation_plan(q0, lift_offset(model, q0, LIFT_M), dt, speeds)
    plan_qd = np.gradient(plan, dt, axis=0)
    kp, kd = PD_GAINS
    qs, qds, taus, touching = [], [], [], 0
    for k in range(len(plan)):
        q, omega, current = obs[lay["q"]], obs[lay["motor_speed"]], obs[lay["current"]]
        qd = omega / gear
        qs.append(q.copy())
        qds.append(qd)
        taus.append(gear * km * current)
        # the nominal model's gravity and friction as feed-forward, a PD on the plan; in volts through R/(ri km)
        tau = pin.computeGeneralizedGravity(model, data, q) + kp * (plan[k] - q) + kd * (plan_qd[k] - qd)
        tau += viscous * plan_qd[k] + coulomb * np.tanh(plan_qd[k] / 0.01)
        volts = res * tau / (gear * km) + kc * omega
        obs, _, terminated, truncated, info = env.step(np.clip(volts / volt_max, -1.0, 1.0).astype(np.float32))
        touching += int(info.get("force_n", 0.0) > 0.0)
        if terminated or truncated:
            break
    q, qd, tau_m = np.array(qs), np.array(qds), np.array(taus)
    qdd = np.zeros_like(qd)
    qdd[1:] = np.diff(qd, axis=0) / dt
    return Record(q, qd, qdd, tau_m, steady[: len(q)], touching)


def identify(env: gym.Env, obs: np.ndarray, fit_mass_scale: bool = True) -> tuple[FrictionFit, Record]:
    """:func:`excite` then :func:`~fpgym.controllers.momentum_observer.fit_friction` on the steady samples, with
    the env's nominal model."""
    rec = excite(env, obs)
    model = build_pinocchio(env_with(env, "drives").robot)
    s = rec.steady
    return fit_friction(model, rec.q[s], rec.qd[s], rec.qdd[s], rec.tau_m[s], fit_mass_scale), rec


def calibrate_episode(env: gym.Env, obs: np.ndarray, fit_mass_scale: bool = True) -> FrictionFit:
    """:func:`identify` on a copy of the PUMA env at its current state (right after ``reset``, observation ``obs``:
    the episode's plant and draws), leaving ``env`` untouched."""
    base = env_with(env, "drives")
    clone = pickle.loads(pickle.dumps(base))
    try:
        fit, _ = identify(clone, np.array(obs, dtype=float), fit_mass_scale)
    finally:
        clone.close()
    return fit


def plant_friction(env: gym.Env) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth for the identification's table and tests (never for a policy): the plant's joint Coulomb
    friction (MuJoCo's ``dof_frictionloss``, plus the smooth model's amplitude) and viscous friction (the
    ``<dcmotor>``'s motor-side ``actuator_damping`` reflected by gear², plus any joint ``dof_damping``) [N·m,
    N·m·s/rad]."""
    base = env_with(env, "drives")
    m, plant = base.plant.model, base.plant
    n = base.robot.dof
    viscous = np.array(m.actuator_damping[:n]) * np.array(m.actuator_gear[:n, 0]) ** 2 + m.dof_damping[:n]
    return np.array(m.dof_frictionloss[:n]) + plant.coulomb_nm, viscous


__all__ = [
    "LIFT_M",
    "SWEEP_RAD",
    "SWEEP_SPEEDS",
    "Record",
    "calibrate_episode",
    "excitation_plan",
    "excite",
    "identify",
    "lift_offset",
    "plant_friction",
]
