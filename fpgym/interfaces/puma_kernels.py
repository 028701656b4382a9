"""Compiled per-period pass of the PUMA's robot interface (numba): its observation and its ``info`` signals, on
what MuJoCo already computed, written into fresh arrays without NumPy temporaries. Each replaces a handful of
NumPy calls on 3- and 6-vectors whose cost is Python's, not arithmetic's (``tests/plant/test_kernels.py`` holds each to
its NumPy form)."""

from __future__ import annotations

import numpy as np
from numba import njit

from fpgym.plant.kernels import period_mean


@njit(cache=True, nogil=True)
def drive_observation(
    qpos: np.ndarray,
    qvel: np.ndarray,
    gear: np.ndarray,
    act: np.ndarray,
    reference: np.ndarray,
    wrench: np.ndarray,
    out: np.ndarray,
) -> None:
    """The PUMA's observation (``fpgym.interfaces.puma.OBS_LAYOUT``): α, ω = ri·α', I, the reference row and, if
    ``wrench`` is not empty, the wrist reading, written into ``out``."""
    n = gear.shape[0]
    for j in range(n):
        out[j] = qpos[j]
        out[n + j] = qvel[j] * gear[j]
        out[2 * n + j] = act[j]
    base = 3 * n
    for i in range(reference.shape[0]):
        out[base + i] = reference[i]
    base += reference.shape[0]
    for i in range(wrench.shape[0]):
        out[base + i] = wrench[i]


@njit(cache=True, nogil=True)
def drive_signals(
    qpos: np.ndarray,
    q_ref: np.ndarray,
    force: np.ndarray,
    steps: int,
    contact_now: np.ndarray,
    contact_pos: np.ndarray,
    tcp: np.ndarray,
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    tau_ref: np.ndarray,
    action: np.ndarray,
    signals: np.ndarray,
) -> float:
    """The PUMA interface's signals into the rows of ``signals``: ``joint_err_deg = (α − α_d)·180/π``,
    ``tau_ext_nm`` — the joint torques of the period's mean ``force`` at the contact point, or at the TCP if the
    tool is not touching just now, ``(axis_j × (p − anchor_j))·f`` from MuJoCo's joint axes and anchors (what
    ``mj_applyFT`` computes; zeros for a period without contact, ``steps == 0``) — and ``torque_err_nm =
    tau_ext − tau_ref``. Returns a·a of the action."""
    n = q_ref.shape[0]
    deg = 180.0 / np.pi
    touching = contact_now[0] != 0.0 or contact_now[1] != 0.0 or contact_now[2] != 0.0
    point = contact_pos if touching else tcp
    fx, fy, fz = force[0], force[1], force[2]
    sq = 0.0
    for j in range(n):
        signals[0, j] = (qpos[j] - q_ref[j]) * deg
        t = 0.0
        if steps > 0:
            rx, ry, rz = point[0] - xanchor[j, 0], point[1] - xanchor[j, 1], point[2] - xanchor[j, 2]
            ax, ay, az = xaxis[j, 0], xaxis[j, 1], xaxis[j, 2]
            t = (ay * rz - az * ry) * fx + (az * rx - ax * rz) * fy + (ax * ry - ay * rx) * fz
        signals[1, j] = t
        signals[2, j] = t - tau_ref[j]
        sq += action[j] * action[j]
    return sq


@njit(cache=True, nogil=True)
def drive_period(
    samples: np.ndarray,
    axis: np.ndarray,
    contact_now: np.ndarray,
    contact_pos: np.ndarray,
    tcp: np.ndarray,
    xaxis: np.ndarray,
    xanchor: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    act: np.ndarray,
    gear: np.ndarray,
    reference: np.ndarray,
    wrench: np.ndarray,
    q_ref: np.ndarray,
    tau_ref: np.ndarray,
    action: np.ndarray,
    period_out: np.ndarray,
    obs: np.ndarray,
    signals: np.ndarray,
) -> tuple[int, float]:
    """The PUMA's whole per-period pass in one call: :func:`period_mean` into ``period_out``, the observation
    (:func:`drive_observation`) into ``obs`` and the signals (:func:`drive_signals`, on the period's mean force)
    into ``signals``. Returns (physics steps in contact, a·a of the action)."""
    steps = period_mean(samples, axis, period_out)
    drive_observation(qpos, qvel, gear, act, reference, wrench, obs)
    sq = drive_signals(
        qpos, q_ref, period_out, steps, contact_now, contact_pos, tcp, xaxis, xanchor, tau_ref, action, signals
    )
    return steps, sq
