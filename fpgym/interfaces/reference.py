"""The joint-space reference of a timed task: the task's planned TCP motion, solved by inverse kinematics with
the tool pointing down, and the desired joint torques of its desired force (what the PUMA observes).

The force the tool must exert on the workpiece is the task's (``spec.desired_wrench``: on a flat surface tilted
from the normal by the friction angle, [FZ] eq. (24), :func:`fpgym.tasks.base.flat_wrench`); its joint torques
are ``Jᵀ [f; 0]`` ([FZ]'s recursion (23)).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from fpgym.robots.kinematics import joint_rates, solve_ik
from fpgym.robots.model import RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.tasks.base import plan_steps

TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
"""Desired tool orientation of the PUMA tasks: tool axis (TCP z) pointing down, into the surface."""


@dataclass(frozen=True)
class Reference:
    """Reference signals sampled at the control instants ``t[k] = k·dt``, k = 0..N (read-only arrays).

    Attributes:
        t: time [s], (N+1,).
        p: TCP position [m], (N+1, 3).
        v: TCP velocity [m/s], (N+1, 3).
        q, qd, qdd: joint angle [rad], velocity [rad/s], acceleration [rad/s²], (N+1, 6).
        force_n: desired normal force [N], (N+1,).
        wrench: desired force exerted BY the tool ON the surface, world axes [N], (N+1, 3) (eq. 24).
        tau_ext: desired joint external torques ``Jᵀ [wrench; 0]`` at q [N·m], joint side, (N+1, 6).
        phase: index into the task's phases, (N+1,).
    """

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    force_n: np.ndarray
    wrench: np.ndarray
    tau_ext: np.ndarray
    phase: np.ndarray = field(repr=False)

    @property
    def steps(self) -> int:
        """N, the number of control steps."""
        return len(self.t) - 1


_CACHE: dict[tuple[Any, str, float], Reference] = {}
_CACHE_SIZE = 16


def build_reference(spec: Any, robot: RobotParams, dt: float) -> Reference:
    """Samples a timed task spec (anything with ``total_s``, ``sample(t)`` and ``desired_wrench(F, p, v)``) at the
    control rate and solves IK along it.

    The result (read-only arrays) is cached per (spec, robot parameter-set name, dt): parameter sets are
    identified by name, so a robot whose kinematics differ must carry another name.
    """
    key = (spec, robot.name, round(dt, 12))
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = _compute_reference(spec, robot, dt)
    return _CACHE[key]


def _compute_reference(spec: Any, robot: RobotParams, dt: float) -> Reference:
    """Samples ``spec.sample(t)`` at the control instants and solves IK along it (tool pointing down)."""
    model = build_pinocchio(robot)
    data = model.createData()
    fid = model.getFrameId(TOOL_FRAME)
    n = plan_steps(spec.total_s, dt)
    t = np.arange(n + 1) * dt
    p, v = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    q, qd, qdd = (np.zeros((n + 1, robot.dof)) for _ in range(3))
    force, wrench, tau = np.zeros(n + 1), np.zeros((n + 1, 3)), np.zeros((n + 1, robot.dof))
    phase = np.zeros(n + 1, dtype=np.int64)
    q_prev = solve_ik(model, data, fid, pin.SE3(TOOL_DOWN, spec.sample(0.0)[0]), np.array(robot.ik_seed), max_iters=200)
    zero3 = np.zeros(3)
    for k, tk in enumerate(t):
        pos, vel, acc, f, ph = spec.sample(tk)
        q_prev = solve_ik(model, data, fid, pin.SE3(TOOL_DOWN, pos), q_prev)
        qd_k, qdd_k, jac = joint_rates(model, data, fid, q_prev, np.r_[vel, zero3], np.r_[acc, zero3])
        w = spec.desired_wrench(f, pos, vel)
        p[k], v[k], q[k], qd[k], qdd[k] = pos, vel, q_prev, qd_k, qdd_k
        force[k], wrench[k], tau[k], phase[k] = f, w, jac[:3].T @ w, ph
    ref = Reference(t, p, v, q, qd, qdd, force, wrench, tau, phase)
    for arr in (t, p, v, q, qd, qdd, force, wrench, tau, phase):
        arr.setflags(write=False)
    return ref
