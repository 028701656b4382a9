"""The torque-split controller's per-step numerics for the nominal variants (``"lq"``, ``"ours"``), compiled.

One `numba <https://numba.pydata.org>`_ kernel, :func:`nominal_step`, does per control step everything
:class:`fpgym.controllers.torque_split.TorqueSplitController`'s NumPy path (the reference implementation) does
with three Pinocchio calls and ≈ 50 small array operations:

* the controller model's rigid-body terms (:func:`robot_terms`): forward kinematics of the serial chain, the
  diagonal of the joint-space inertia (reflected rotor inertia included), recursive Newton–Euler inverse dynamics
  with gravity, and the tool's Jacobian in the local world-aligned frame — from the same placements and inertias
  the Pinocchio model is built of (:func:`geometry_table`), held to Pinocchio's ``crba``/``rnea``/
  ``computeFrameJacobian`` to 1e-12 in ``tests/plant/test_kernels.py``;
* the backward-difference motor acceleration, the load terms, the sensorless torque estimate, the normal-force
  loop of ``"ours"`` (least-squares force estimate, integral, the ``J⁻¹ S J`` projection with a 6 × 6 solve),
  law (16) with the correction unit (20) as the fused linear map, the memory for the next step, and (optionally)
  the normalised, clipped action.

It reads and writes only arrays the controller allocated once (:class:`KernelBuffers`); nothing is allocated per
step. ``tests/plant/test_kernels.py`` holds its amplifier inputs to the NumPy path's to 1e-12 V over whole episodes.
The law's coefficients come from :meth:`TorqueSplitController._nominal_law_coefficients` (the numbers the NumPy
path's matrix is made of). Compiled on first use and cached on disk (``cache=True``: a few seconds once per
machine, then a fraction of a second per process).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# rows of KernelBuffers.mem (n values each)
(
    P_RI,
    P_INV_RI,
    P_INV_RI2,
    P_KM,
    P_J,
    P_KV,
    P_MDF,
    P_ARM,
    P_JN,
    P_D1,
    P_D2,
    P_D3,
    P_D2EN,
    P_D3EN,
    P_A23,
    P_A32,
    P_A33,
    P_CR,
    P_UMAX,
) = range(19)  # the drives' and the law's constants
N_PARAMS = 19
COEF = 19  # 13 rows: the fused map's coefficients, in the order of TorqueSplitController._SIGNALS
OMEGA_P, OMEGA_PP, OMEGADOT_P, HS_P, TLOAD_P, X3D_P = range(32, 38)  # the memory for the next step
W_OMEGADOT, W_HS, W_JT, W_TLOAD, W_NHAT, W_ND, W_E1, W_E2 = range(38, 46)  # this step's signals
R_QD, R_QDD, R_MDIAG, R_TAU = range(46, 50)  # the rigid-body terms' inputs and outputs
JAC = 50  # 6 rows: the tool's Jacobian (local world-aligned: linear rows 0–2, angular 3–5)
MEM_ROWS = 56
# entries of KernelBuffers.vals
(
    C_DT,
    C_INV_CS,
    C_ACCEL_ORDER,
    C_SIGN_MEASURED,
    C_KI,
    C_KP,
    C_CORRECTION,
    S_SAMPLES,
    S_FORCE_INTEGRAL,
    S_FORCE_HAT,
    C_GATE,
    C_INTEGRAL_MAX,
    C_FREE_MAX,
    C_CONTACT_N,
    C_SAT_HOLD,
    S_SATURATED,
) = range(16)
N_VALS = 16
CONFIG = (
    C_DT,
    C_INV_CS,
    C_ACCEL_ORDER,
    C_SIGN_MEASURED,
    C_KI,
    C_KP,
    C_CORRECTION,
    C_GATE,
    C_INTEGRAL_MAX,
    C_FREE_MAX,
    C_CONTACT_N,
    C_SAT_HOLD,
)
"""The entries of ``vals`` that hold the controller's constants, in the order :meth:`KernelBuffers.allocate` takes."""
GEO_COLS = 25  # per joint: placement rotation (9), translation (3), mass (1), COM (3), inertia about the COM (9)


def geometry_table(model: object, frame_id: int) -> np.ndarray:
    """The serial chain of a Pinocchio model of revolute-z joints as the kernel reads it: row i (joint i+1) its
    placement in the parent joint frame, its body's mass, COM and inertia about the COM (joint frame); the last
    row the tool frame in the last joint frame (rotation 9, translation 3) and gravity (3) [SI units]."""
    n = model.njoints - 1
    geo = np.zeros((n + 1, GEO_COLS))
    for i in range(n):
        placement, inertia = model.jointPlacements[i + 1], model.inertias[i + 1]
        geo[i, 0:9] = np.asarray(placement.rotation).ravel()
        geo[i, 9:12] = placement.translation
        geo[i, 12] = inertia.mass
        geo[i, 13:16] = inertia.lever
        geo[i, 16:25] = np.asarray(inertia.inertia).ravel()
    frame = model.frames[frame_id]
    if frame.parentJoint != n:
        raise ValueError("the tool frame must be on the last joint")
    geo[n, 0:9] = np.asarray(frame.placement.rotation).ravel()
    geo[n, 9:12] = frame.placement.translation
    geo[n, 12:15] = model.gravity.linear
    return geo


@dataclass
class KernelBuffers:
    """What :func:`nominal_step` reads and writes, allocated once per controller.

    Attributes:
        x: the packed inputs α, ω, I, α_d, ω_d, ω_d' (n each; the PUMA observation's first 6n floats).
        geo: the controller model's chain (:func:`geometry_table`).
        mem: the per-joint rows (constants, coefficients, memory, this step's signals, rigid-body terms;
            ``P_*``, ``COEF``, ...).
        vals: the options and scalar state (``C_*``, ``S_*``).
        lu: n × (n+1) scratch for the solve.
        scratch: n × 45 scratch for the rigid-body recursion.
        no_scale, no_action: empty arrays (no normalised action wanted).
    """

    x: np.ndarray
    geo: np.ndarray
    mem: np.ndarray
    vals: np.ndarray
    lu: np.ndarray
    scratch: np.ndarray
    no_scale: np.ndarray
    no_action: np.ndarray

    @staticmethod
    def allocate(n: int, geo: np.ndarray, params: np.ndarray, coef: np.ndarray, config: np.ndarray) -> KernelBuffers:
        """Buffers for ``n`` joints around the given constants (``params``: :data:`N_PARAMS` rows, ``coef``: 13 rows,
        ``config``: the :data:`CONFIG` values in that order)."""
        mem = np.zeros((MEM_ROWS, n))
        mem[:N_PARAMS] = params
        mem[COEF : COEF + 13] = coef
        vals = np.zeros(N_VALS)
        vals[list(CONFIG)] = config
        vals[S_FORCE_HAT] = math.nan
        return KernelBuffers(
            np.zeros(6 * n),
            np.ascontiguousarray(geo, dtype=float),
            mem,
            vals,
            np.zeros((n, n + 1)),
            np.zeros((n, 45)),
            np.zeros(0),
            np.zeros(0, dtype=np.float32),
        )


@njit(cache=True, nogil=True)
def _cross(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> tuple[float, float, float]:
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, nogil=True)
def robot_terms(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    geo: np.ndarray,
    armature: np.ndarray,
    s: np.ndarray,
    m_diag: np.ndarray,
    tau: np.ndarray,
    jac: np.ndarray,
    want_jac: bool,
) -> None:
    """Rigid-body terms of a serial chain of revolute-z joints (world-frame recursions, as Pinocchio's ``crba``,
    ``rnea`` and ``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` give them): ``m_diag`` = diag M(q) with the
    armature, ``tau`` = M(q) qdd + C(q, qd) qd + g(q) (+ armature·qdd), and, with ``want_jac``, the tool's 6 × n
    Jacobian. ``s`` is n × 45 scratch."""
    n = q.shape[0]
    # forward pass: kinematics, velocities and accelerations (base at rest, gravity as a base acceleration)
    for j in range(n):
        if j == 0:
            p00, p01, p02, p10, p11, p12, p20, p21, p22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
            pox, poy, poz = 0.0, 0.0, 0.0
            pwx, pwy, pwz = 0.0, 0.0, 0.0
            pax, pay, paz = 0.0, 0.0, 0.0
            pox_a, poy_a, poz_a = -geo[n, 12], -geo[n, 13], -geo[n, 14]
        else:
            r = s[j - 1]
            p00, p01, p02, p10, p11, p12, p20, p21, p22 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
            pox, poy, poz = r[9], r[10], r[11]
            pwx, pwy, pwz = r[18], r[19], r[20]
            pax, pay, paz = r[21], r[22], r[23]
            pox_a, poy_a, poz_a = r[27], r[28], r[29]
        g = geo[j]
        # A = R_parent · R_placement
        a00 = p00 * g[0] + p01 * g[3] + p02 * g[6]
        a01 = p00 * g[1] + p01 * g[4] + p02 * g[7]
        a02 = p00 * g[2] + p01 * g[5] + p02 * g[8]
        a10 = p10 * g[0] + p11 * g[3] + p12 * g[6]
        a11 = p10 * g[1] + p11 * g[4] + p12 * g[7]
        a12 = p10 * g[2] + p11 * g[5] + p12 * g[8]
        a20 = p20 * g[0] + p21 * g[3] + p22 * g[6]
        a21 = p20 * g[1] + p21 * g[4] + p22 * g[7]
        a22 = p20 * g[2] + p21 * g[5] + p22 * g[8]
        c, sn = math.cos(q[j]), math.sin(q[j])
        out = s[j]
        # R = A · Rz(q)
        out[0], out[1], out[2] = c * a00 + sn * a01, -sn * a00 + c * a01, a02
        out[3], out[4], out[5] = c * a10 + sn * a11, -sn * a10 + c * a11, a12
        out[6], out[7], out[8] = c * a20 + sn * a21, -sn * a20 + c * a21, a22
        # origin: o = o_parent + R_parent · p_placement
        ox = pox + p00 * g[9] + p01 * g[10] + p02 * g[11]
        oy = poy + p10 * g[9] + p11 * g[10] + p12 * g[11]
        oz = poz + p20 * g[9] + p21 * g[10] + p22 * g[11]
        out[9], out[10], out[11] = ox, oy, oz
        zx, zy, zz = a02, a12, a22
        out[12], out[13], out[14] = zx, zy, zz
        # COM: c = o + R · com
        cx = ox + out[0] * g[13] + out[1] * g[14] + out[2] * g[15]
        cy = oy + out[3] * g[13] + out[4] * g[14] + out[5] * g[15]
        cz = oz + out[6] * g[13] + out[7] * g[14] + out[8] * g[15]
        out[15], out[16], out[17] = cx, cy, cz
        # world inertia about the COM: Iw = R Ic Rᵀ
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for k in range(3):
                    rik = out[3 * a + k]
                    for m in range(3):
                        acc += rik * g[16 + 3 * k + m] * out[3 * b + m]
                out[36 + 3 * a + b] = acc
        # angular velocity and acceleration
        v = qd[j]
        wx, wy, wz = pwx + v * zx, pwy + v * zy, pwz + v * zz
        kx, ky, kz = _cross(pwx, pwy, pwz, zx, zy, zz)
        alx = pax + qdd[j] * zx + v * kx
        aly = pay + qdd[j] * zy + v * ky
        alz = paz + qdd[j] * zz + v * kz
        out[18], out[19], out[20] = wx, wy, wz
        out[21], out[22], out[23] = alx, aly, alz
        # linear acceleration of the joint origin (fixed in the parent body)
        dx, dy, dz = ox - pox, oy - poy, oz - poz
        t1 = _cross(pax, pay, paz, dx, dy, dz)
        t2 = _cross(pwx, pwy, pwz, dx, dy, dz)
        t3 = _cross(pwx, pwy, pwz, t2[0], t2[1], t2[2])
        aox, aoy, aoz = pox_a + t1[0] + t3[0], poy_a + t1[1] + t3[1], poz_a + t1[2] + t3[2]
        out[27], out[28], out[29] = aox, aoy, aoz
        # COM acceleration, the body's force and moment (about its COM)
        rx, ry, rz = cx - ox, cy - oy, cz - oz
        u1 = _cross(alx, aly, alz, rx, ry, rz)
        u2 = _cross(wx, wy, wz, rx, ry, rz)
        u3 = _cross(wx, wy, wz, u2[0], u2[1], u2[2])
        mass = g[12]
        out[30] = mass * (aox + u1[0] + u3[0])
        out[31] = mass * (aoy + u1[1] + u3[1])
        out[32] = mass * (aoz + u1[2] + u3[2])
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = (
            out[36],
            out[37],
            out[38],
            out[39],
            out[40],
            out[41],
            out[42],
            out[43],
            out[44],
        )
        iwx = i00 * wx + i01 * wy + i02 * wz
        iwy = i10 * wx + i11 * wy + i12 * wz
        iwz = i20 * wx + i21 * wy + i22 * wz
        gyr = _cross(wx, wy, wz, iwx, iwy, iwz)
        out[33] = i00 * alx + i01 * aly + i02 * alz + gyr[0]
        out[34] = i10 * alx + i11 * aly + i12 * alz + gyr[1]
        out[35] = i20 * alx + i21 * aly + i22 * alz + gyr[2]
    # backward pass: the wrench each joint transmits, about its origin; τ = n · z
    fx = fy = fz = 0.0
    nx = ny = nz = 0.0
    for j in range(n - 1, -1, -1):
        r = s[j]
        ox, oy, oz = r[9], r[10], r[11]
        if j < n - 1:  # the child's wrench, moved from its origin to this one
            ch = s[j + 1]
            m1 = _cross(ch[9] - ox, ch[10] - oy, ch[11] - oz, fx, fy, fz)
            nx, ny, nz = nx + m1[0], ny + m1[1], nz + m1[2]
        m2 = _cross(r[15] - ox, r[16] - oy, r[17] - oz, r[30], r[31], r[32])
        nx, ny, nz = nx + r[33] + m2[0], ny + r[34] + m2[1], nz + r[35] + m2[2]
        fx, fy, fz = fx + r[30], fy + r[31], fz + r[32]
        tau[j] = nx * r[12] + ny * r[13] + nz * r[14] + armature[j] * qdd[j]
    # diag M: Σ over the subtree of m |z_j × (c_k − o_j)|² + z_jᵀ I_k z_j, plus the armature
    for j in range(n):
        r = s[j]
        zx, zy, zz = r[12], r[13], r[14]
        acc = armature[j]
        for k in range(j, n):
            b = s[k]
            cr = _cross(zx, zy, zz, b[15] - r[9], b[16] - r[10], b[17] - r[11])
            acc += geo[k, 12] * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2])
            acc += (
                zx * (b[36] * zx + b[37] * zy + b[38] * zz)
                + zy * (b[39] * zx + b[40] * zy + b[41] * zz)
                + zz * (b[42] * zx + b[43] * zy + b[44] * zz)
            )
        m_diag[j] = acc
    if want_jac:  # the tool point: o_n + R_n · p_tool
        last = s[n - 1]
        t = geo[n]
        px = last[9] + last[0] * t[9] + last[1] * t[10] + last[2] * t[11]
        py = last[10] + last[3] * t[9] + last[4] * t[10] + last[5] * t[11]
        pz = last[11] + last[6] * t[9] + last[7] * t[10] + last[8] * t[11]
        for j in range(n):
            r = s[j]
            lin = _cross(r[12], r[13], r[14], px - r[9], py - r[10], pz - r[11])
            jac[0, j], jac[1, j], jac[2, j] = lin[0], lin[1], lin[2]
            jac[3, j], jac[4, j], jac[5, j] = r[12], r[13], r[14]


@njit(cache=True, nogil=True)
def _solve_in_place(lu: np.ndarray, n: int) -> bool:
    """Gaussian elimination with partial pivoting on the augmented ``n × (n+1)`` system ``lu`` (the solution is
    left in its last column); ``False`` for a singular matrix."""
    for col in range(n):
        pivot, best = col, abs(lu[col, col])
        for r in range(col + 1, n):
            v = abs(lu[r, col])
            if v > best:
                pivot, best = r, v
        if best == 0.0:
            return False
        if pivot != col:
            for c in range(col, n + 1):
                tmp = lu[col, c]
                lu[col, c] = lu[pivot, c]
                lu[pivot, c] = tmp
        inv = 1.0 / lu[col, col]
        for r in range(col + 1, n):
            f = lu[r, col] * inv
            if f != 0.0:
                for c in range(col + 1, n + 1):
                    lu[r, c] -= f * lu[col, c]
    for r in range(n - 1, -1, -1):
        acc = lu[r, n]
        for c in range(r + 1, n):
            acc -= lu[r, c] * lu[c, n]
        lu[r, n] = acc / lu[r, r]
    return math.isfinite(lu[0, n])


@njit(cache=True, nogil=True)
def nominal_step(
    x: np.ndarray,
    tau_ext_d: np.ndarray,
    force_d_n: float,
    force_dir: np.ndarray,
    force_on: bool,
    force_measured_n: float,
    geo: np.ndarray,
    mem: np.ndarray,
    vals: np.ndarray,
    lu: np.ndarray,
    scratch: np.ndarray,
    out: np.ndarray,
    scale: np.ndarray,
    action: np.ndarray,
) -> bool:
    """One step of law (16) + correction unit (20) (and ``"ours"``' force loop when ``force_on``): writes Ũ [V]
    to ``out`` and, if ``scale`` is not empty, ``clip(Ũ·scale, −1, 1)`` to ``action``.

    Args:
        x: α, ω, I, α_d, ω_d, ω_d' (n each) [rad, rad/s, A, rad, rad/s, rad/s²].
        tau_ext_d: desired joint external torques n_d, joint side [N·m].
        force_d_n: desired normal force [N]; force_dir: the force the tool exerts per newton, world axes.
        force_on: run the force loop (``"ours"`` in a force-controlled phase).
        force_measured_n: the normal force the loop runs on when finite (a force sensor's) [N]; nan: the
            current-based estimate F̂. The integral moves only while this force is at or above ``vals[C_GATE]``
            (contact gating) and stays within ``±vals[C_INTEGRAL_MAX]`` [N·s] (anti-windup), within
            ``±vals[C_FREE_MAX]`` while this force is below ``vals[C_CONTACT_N]`` (out of contact); with
            ``vals[C_SAT_HOLD]`` it does not grow in magnitude after a step where a drive's Ũ reached its limit
            ``P_UMAX`` (conditional integration).
        geo, mem, vals, lu, scratch: :class:`KernelBuffers`.

    Returns:
        ``False`` when the Jacobian is singular (nothing is remembered then).
    """
    n = out.shape[0]
    q, omega, current = x[0:n], x[n : 2 * n], x[2 * n : 3 * n]
    q_d, omega_d, omegadot_d = x[3 * n : 4 * n], x[4 * n : 5 * n], x[5 * n : 6 * n]
    dt = vals[C_DT]
    samples = int(vals[S_SAMPLES])
    order1 = vals[C_ACCEL_ORDER] == 1.0
    measured = vals[C_SIGN_MEASURED] != 0.0
    inv_cs = vals[C_INV_CS]
    half_inv_dt = 0.5 / dt
    inv_ri = mem[P_INV_RI]
    for j in range(n):  # joint speeds and the coupling acceleration, for the rigid-body terms
        mem[R_QD, j] = omega[j] * inv_ri[j]
        mem[R_QDD, j] = omegadot_d[j] * inv_ri[j]
    robot_terms(
        q, mem[R_QD], mem[R_QDD], geo, mem[P_ARM], scratch, mem[R_MDIAG], mem[R_TAU], mem[JAC : JAC + 6], force_on
    )
    # motor acceleration, load terms, sensorless torque estimate (docs/torque_split.md)
    for j in range(n):
        if samples == 0:
            w_dot = 0.0
        elif samples == 1 or order1:
            w_dot = (omega[j] - mem[OMEGA_P, j]) / dt
        else:
            w_dot = (3.0 * omega[j] - 4.0 * mem[OMEGA_P, j] + mem[OMEGA_PP, j]) * half_inv_dt
        m_diag = mem[R_MDIAG, j]
        hs = (m_diag - mem[P_ARM, j]) * mem[P_INV_RI2, j]
        load = (mem[R_TAU, j] - m_diag * mem[R_QDD, j]) * inv_ri[j]
        jt = mem[P_J, j] + hs
        sgn = omega[j] if measured else omega_d[j]
        t_load = mem[P_KV, j] * omega[j] + load + mem[P_MDF, j] * math.tanh(sgn * inv_cs)
        mem[W_OMEGADOT, j] = w_dot
        mem[W_HS, j] = hs
        mem[W_JT, j] = jt
        mem[W_TLOAD, j] = t_load
        mem[W_NHAT, j] = mem[P_KM, j] * current[j] - jt * w_dot - t_load
        mem[W_ND, j] = tau_ext_d[j] * inv_ri[j]
        mem[W_E1, j] = q[j] - q_d[j]
        mem[W_E2, j] = omega[j] - omega_d[j]
    # the normal-force loop of "ours": F̂ by least squares, its integral, J⁻¹ S J on the motion errors
    force_hat = math.nan
    integral = vals[S_FORCE_INTEGRAL]
    if force_on:
        num = 0.0
        den = 0.0
        for j in range(n):
            g = force_dir[0] * mem[JAC, j] + force_dir[1] * mem[JAC + 1, j] + force_dir[2] * mem[JAC + 2, j]
            num += g * (mem[P_RI, j] * mem[W_NHAT, j])
            den += g * g
        force_hat = num / den if math.isnan(force_measured_n) else force_measured_n
        err = force_d_n - force_hat
        # conditional integration: not while a drive saturated at the last step and the error would grow it
        held = vals[S_SATURATED] != 0.0 and err * integral > 0.0
        if force_hat >= vals[C_GATE] and not held:
            integral += dt * err
            limit = vals[C_INTEGRAL_MAX]
            if force_hat < vals[C_CONTACT_N] and vals[C_FREE_MAX] < limit:  # out of contact: the approach limit
                limit = vals[C_FREE_MAX]
            integral = -limit if integral < -limit else (limit if integral > limit else integral)
        df = vals[C_KI] * integral + vals[C_KP] * err
        s1 = 0.0
        s2 = 0.0
        for j in range(n):
            jz = mem[JAC + 2, j]
            jz_r = jz * inv_ri[j]
            mem[W_ND, j] -= jz_r * df
            s1 += jz * mem[W_E1, j]
            s2 += jz_r * mem[W_E2, j]
            for c in range(n):
                lu[j, c] = mem[JAC + j, c]
            lu[j, n] = 1.0 if j == 2 else 0.0  # e_z
        if not _solve_in_place(lu, n):
            return False
        for j in range(n):
            sol = lu[j, n]
            mem[W_E1, j] -= sol * s1
            mem[W_E2, j] -= (mem[P_RI, j] * sol) * s2
    # law (16) and correction unit (20): the fused map, or step by step on the first sample (as the reference)
    normalise = scale.shape[0] == n
    saturated = False
    for j in range(n):
        w_dot, hs, jt, t_load = mem[W_OMEGADOT, j], mem[W_HS, j], mem[W_JT, j], mem[W_TLOAD, j]
        n_hat, nd, e1, e2 = mem[W_NHAT, j], mem[W_ND, j], mem[W_E1, j], mem[W_E2, j]
        jn = mem[P_JN, j]
        x3d = jn * omegadot_d[j] + nd
        excess = jt - jn
        if samples == 0:
            x3 = jn * w_dot + n_hat
            theta2 = mem[P_A23, j] * (nd - n_hat)
            theta3 = mem[P_A32, j] * omega_d[j] + mem[P_A33, j] * x3d
            u = (
                -mem[P_D1, j] * e1
                + -mem[P_D2, j] * e2
                - mem[P_D3, j] * (x3 - x3d)
                + mem[P_D2EN, j] * theta2
                + mem[P_D3EN, j] * theta3
            )
            if vals[C_CORRECTION] != 0.0:
                u = u + mem[P_CR, j] * (t_load + excess * w_dot)
        else:
            u = mem[COEF, j] * e1
            u += mem[COEF + 1, j] * e2
            u += mem[COEF + 2, j] * w_dot
            u += mem[COEF + 3, j] * omegadot_d[j]
            u += mem[COEF + 4, j] * n_hat
            u += mem[COEF + 5, j] * nd
            u += mem[COEF + 6, j] * omega_d[j]
            u += mem[COEF + 7, j] * mem[X3D_P, j]
            u += mem[COEF + 8, j] * t_load
            u += mem[COEF + 9, j] * mem[TLOAD_P, j]
            u += mem[COEF + 10, j] * (excess * w_dot)
            u += mem[COEF + 11, j] * ((hs - mem[HS_P, j]) * w_dot)
            u += mem[COEF + 12, j] * (excess * mem[OMEGADOT_P, j])
        out[j] = u
        if abs(u) >= mem[P_UMAX, j]:
            saturated = True
        if normalise:
            v = u * scale[j]
            action[j] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
        # memory for the next step
        mem[OMEGA_PP, j] = mem[OMEGA_P, j]
        mem[OMEGA_P, j] = omega[j]
        mem[OMEGADOT_P, j] = w_dot
        mem[HS_P, j] = hs
        mem[TLOAD_P, j] = t_load
        mem[X3D_P, j] = x3d
    vals[S_SAMPLES] = min(samples + 1, 2)
    vals[S_FORCE_INTEGRAL] = integral
    vals[S_FORCE_HAT] = force_hat
    vals[S_SATURATED] = 1.0 if (saturated and vals[C_SAT_HOLD] != 0.0) else 0.0
    return True
