"""Inverse kinematics and differential kinematics on a Pinocchio model (used by task planners and experts)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fpgym.robots.model import RobotParams

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class IKError(RuntimeError):
    """Raised when inverse kinematics does not converge."""


def solve_ik(
    model: pin.Model,
    data: pin.Data,
    frame_id: int,
    oMdes: pin.SE3,
    q0: np.ndarray,
    *,
    tol: float = 1e-20,
    max_iters: int = 100,
    damping: float = 1e-10,
) -> np.ndarray:
    """Damped least-squares (Levenberg–Marquardt) IK for a full 6-D pose target.

    The error is ``log6(oMf⁻¹ oMdes)`` in the frame (LOCAL), so the solution converges quadratically from a
    nearby warm start (one or two iterations along a smooth path).

    Args:
        model: Pinocchio model.
        data: its data (overwritten).
        frame_id: the controlled frame.
        oMdes: the target pose of that frame in the world.
        q0: the warm start.
        tol: stop when the squared error norm drops below this.
        max_iters: iteration cap.
        damping: Levenberg–Marquardt damping λ² added to J Jᵀ.

    Returns:
        The joint angles [rad].

    Raises:
        IKError: if the error is still above ``sqrt(tol)`` after ``max_iters``.
    """
    q = np.array(q0, dtype=float)
    err = np.inf
    for _ in range(max_iters):
        pin.forwardKinematics(model, data, q)
        oMf = pin.updateFramePlacement(model, data, frame_id)
        e = pin.log6(oMf.actInv(oMdes)).vector
        err = float(e @ e)
        if err < tol:
            return q
        jac = pin.computeFrameJacobian(model, data, q, frame_id, pin.ReferenceFrame.LOCAL)
        jac = pin.Jlog6(oMf.actInv(oMdes)) @ jac
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), e)
        q = q + dq
    raise IKError(f"IK did not converge: |error|² = {err:.3e} after {max_iters} iterations")


def joint_rates(
    model: pin.Model,
    data: pin.Data,
    frame_id: int,
    q: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint velocity and acceleration that realise a frame twist and classical acceleration.

    Args:
        model: Pinocchio model (6 DOF, square Jacobian).
        data: its data (overwritten).
        frame_id: the frame.
        q: joint angles [rad].
        twist: ``[v; ω]`` of the frame origin in world-aligned axes [m/s, rad/s].
        accel: classical ``[a; ω̇]`` of the frame origin in world-aligned axes [m/s², rad/s²].

    Returns:
        ``(qd, qdd, J)``: joint velocity [rad/s], acceleration [rad/s²] and the LOCAL_WORLD_ALIGNED Jacobian.
    """
    jac = pin.computeFrameJacobian(model, data, q, frame_id, LWA)
    qd = np.linalg.solve(jac, twist)
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    drift = pin.getFrameClassicalAcceleration(model, data, frame_id, LWA).vector
    qdd = np.linalg.solve(jac, accel - drift)
    return qd, qdd, jac


def reach_sphere(robot: RobotParams) -> tuple[np.ndarray, float]:
    """A sphere that holds every point the robot's TCP can reach (world): centred on joint 1's axis at the height
    of joint 2's origin, its radius the distance of joint 2's origin from that axis plus the lengths of every
    later link and of the tool — a conservative bound, for refusing a target before any IK runs."""
    pose = robot.mount * robot.joints[0].placement * robot.joints[1].placement  # joint 2's frame at q = 0
    base = robot.mount * robot.joints[0].placement
    axis = base.rot[:, 2]
    rel = pose.pos - base.pos
    along = float(rel @ axis)
    center = base.pos + along * axis
    radius = float(np.linalg.norm(rel - along * axis))
    radius += sum(float(np.linalg.norm(j.placement.pos)) for j in robot.joints[2:])
    return center, radius + float(np.linalg.norm(robot.tool.pos))


def check_reach(robot: RobotParams, points: np.ndarray, name: str) -> None:
    """Raises a ``ValueError`` naming the kwarg ``name`` if a point [m] lies outside :func:`reach_sphere`."""
    center, radius = reach_sphere(robot)
    distance = np.linalg.norm(np.atleast_2d(points) - center, axis=1)
    if distance.max() > radius:
        raise ValueError(
            f"{name} puts the task out of the robot's reach: a point {distance.max():.3f} m from the "
            f"shoulder, which reaches {radius:.3f} m at most"
        )
