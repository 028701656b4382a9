"""The torque-split controller's per-step numerics for the nominal variants (``"lq"``, ``"ours"``), compiled.

One `numba <https://numba.pydata.org>`_ kernel, :func:`nominal_step`, does per control step what
:class:`fpgym.controllers.torque_split.TorqueSplitController`'s NumPy path (the reference implementation) does
in ≈ 50 small array operations: the backward-difference motor acceleration, the controller model's load terms
from the joint-space inertia and inverse dynamics Pinocchio computed, the sensorless torque estimate, the
normal-force loop of ``"ours"`` (least-squares force estimate, integral, the ``J⁻¹ S J`` projection with a 6 × 6
solve), law (16) with the correction unit (20) as the fused linear map, and the memory for the next step. It
reads and writes only arrays the controller allocated once (:class:`KernelBuffers`); nothing is allocated per
step. ``tests/test_controllers.py`` holds it to the NumPy path to 1e-12 over whole episodes.

The law's coefficients come from :meth:`TorqueSplitController._nominal_law_coefficients` (the same numbers the
NumPy path's matrix is made of), so the two implementations differ only in the order of floating-point sums.
Compiled on first use and cached on disk (``cache=True``: a few seconds once per machine, then ≈ 0.1 s per
process).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# rows of KernelBuffers.state (6 each)
OMEGA_P, OMEGA_PP, OMEGADOT_P, HS_P, TLOAD_P, X3D_P = range(6)
# rows of KernelBuffers.params (6 each)
P_RI, P_INV_RI, P_INV_RI2, P_KM, P_J, P_KV, P_MDF, P_ARM, P_JN = range(9)
P_D1, P_D2, P_D3, P_D2EN, P_D3EN, P_A23, P_A32, P_A33, P_CR = range(9, 18)
# entries of KernelBuffers.config
C_DT, C_INV_CS, C_ACCEL_ORDER, C_SIGN_MEASURED, C_KI, C_KP, C_CORRECTION, C_FORCE_LOOP = range(8)
# entries of KernelBuffers.scalars
S_SAMPLES, S_FORCE_INTEGRAL, S_FORCE_HAT = range(3)
# rows of KernelBuffers.work (this step's signals, 6 each)
W_OMEGADOT, W_HS, W_JT, W_TLOAD, W_NHAT, W_ND, W_E1, W_E2 = range(8)


@dataclass
class KernelBuffers:
    """What :func:`nominal_step` reads and writes, allocated once per controller.

    Attributes:
        coef: the fused map's 13 coefficient rows (6 each), in the order of ``TorqueSplitController._SIGNALS``.
        params: the drives' and the law's per-joint constants (rows ``P_*``).
        config: the options as numbers (``C_*``).
        state: the memory for the next step (rows ``OMEGA_P`` ...).
        work: this step's signals (rows ``W_*``: ω', H*, Jt, T_load, n̂*, n*d, e1, e2).
        scalars: samples remembered (0, 1, 2), the force integral [N·s], the last force estimate [N].
        lu: 6 × 7 scratch for the solve.
        qd, qdd: joint speed ω/ri and the coupling acceleration ω_d'/ri, written before the Pinocchio calls.
    """

    coef: np.ndarray
    params: np.ndarray
    config: np.ndarray
    state: np.ndarray
    work: np.ndarray
    scalars: np.ndarray
    lu: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @staticmethod
    def allocate(n: int, coef: np.ndarray, params: np.ndarray, config: np.ndarray) -> "KernelBuffers":
        """Buffers for ``n`` joints around the given constants (copied, C-contiguous)."""
        scalars = np.zeros(3)
        scalars[S_FORCE_HAT] = math.nan
        return KernelBuffers(np.ascontiguousarray(coef, dtype=float), np.ascontiguousarray(params, dtype=float),
                             np.ascontiguousarray(config, dtype=float), np.zeros((6, n)), np.zeros((8, n)), scalars,
                             np.zeros((n, n + 1)), np.zeros(n), np.zeros(n))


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
def nominal_step(q: np.ndarray, omega: np.ndarray, current: np.ndarray, q_d: np.ndarray, omega_d: np.ndarray,
                 omegadot_d: np.ndarray, tau_ext_d: np.ndarray, force_d_n: float, force_dir: np.ndarray,
                 force_on: bool, mass: np.ndarray, tau_rnea: np.ndarray, jac: np.ndarray, coef: np.ndarray,
                 par: np.ndarray, cfg: np.ndarray, state: np.ndarray, scal: np.ndarray, lu: np.ndarray,
                 work: np.ndarray, qdd: np.ndarray, out: np.ndarray) -> bool:
    """One step of law (16) + correction unit (20) (and ``"ours"``' force loop when ``force_on``); writes Ũ [V]
    to ``out``. Arguments as in ``TorqueSplitController.__call__``, plus Pinocchio's joint-space inertia
    ``mass`` (reflected rotor inertia on its diagonal), ``tau_rnea`` = RNEA(q, ω/ri, ``qdd``), the tool's
    Jacobian ``jac`` (local world-aligned, 6 × n; read only when ``force_on``) and the buffers of
    :class:`KernelBuffers`. Returns ``False`` when the Jacobian is singular (nothing is remembered then)."""
    n = q.shape[0]
    dt = cfg[C_DT]
    samples = int(scal[S_SAMPLES])
    order1 = cfg[C_ACCEL_ORDER] == 1.0
    measured = cfg[C_SIGN_MEASURED] != 0.0
    inv_cs = cfg[C_INV_CS]
    half_inv_dt = 0.5 / dt
    # motor acceleration, load terms, sensorless torque estimate (docs/torque_split.md)
    for j in range(n):
        if samples == 0:
            w_dot = 0.0
        elif samples == 1 or order1:
            w_dot = (omega[j] - state[OMEGA_P, j]) / dt
        else:
            w_dot = (3.0 * omega[j] - 4.0 * state[OMEGA_P, j] + state[OMEGA_PP, j]) * half_inv_dt
        m_diag = mass[j, j]
        hs = (m_diag - par[P_ARM, j]) * par[P_INV_RI2, j]
        load = (tau_rnea[j] - m_diag * qdd[j]) * par[P_INV_RI, j]
        jt = par[P_J, j] + hs
        sgn = omega[j] if measured else omega_d[j]
        t_load = par[P_KV, j] * omega[j] + load + par[P_MDF, j] * math.tanh(sgn * inv_cs)
        work[W_OMEGADOT, j] = w_dot
        work[W_HS, j] = hs
        work[W_JT, j] = jt
        work[W_TLOAD, j] = t_load
        work[W_NHAT, j] = par[P_KM, j] * current[j] - jt * w_dot - t_load
        work[W_ND, j] = tau_ext_d[j] * par[P_INV_RI, j]
        work[W_E1, j] = q[j] - q_d[j]
        work[W_E2, j] = omega[j] - omega_d[j]
    # the normal-force loop of "ours": F̂ by least squares, its integral, J⁻¹ S J on the motion errors
    force_hat = math.nan
    integral = scal[S_FORCE_INTEGRAL]
    if force_on:
        num = 0.0
        den = 0.0
        for j in range(n):
            g = force_dir[0] * jac[0, j] + force_dir[1] * jac[1, j] + force_dir[2] * jac[2, j]
            num += g * (par[P_RI, j] * work[W_NHAT, j])
            den += g * g
        force_hat = num / den
        err = force_d_n - force_hat
        integral += dt * err
        df = cfg[C_KI] * integral + cfg[C_KP] * err
        s1 = 0.0
        s2 = 0.0
        for j in range(n):
            jz_r = jac[2, j] * par[P_INV_RI, j]
            work[W_ND, j] -= jz_r * df
            s1 += jac[2, j] * work[W_E1, j]
            s2 += jz_r * work[W_E2, j]
            for c in range(n):
                lu[j, c] = jac[j, c]
            lu[j, n] = 1.0 if j == 2 else 0.0  # e_z
        if not _solve_in_place(lu, n):
            return False
        for j in range(n):
            x = lu[j, n]
            work[W_E1, j] -= x * s1
            work[W_E2, j] -= (par[P_RI, j] * x) * s2
    # law (16) and correction unit (20): the fused map, or step by step on the first sample (as the reference)
    for j in range(n):
        w_dot, hs, jt, t_load = work[W_OMEGADOT, j], work[W_HS, j], work[W_JT, j], work[W_TLOAD, j]
        n_hat, nd, e1, e2 = work[W_NHAT, j], work[W_ND, j], work[W_E1, j], work[W_E2, j]
        jn = par[P_JN, j]
        x3d = jn * omegadot_d[j] + nd
        excess = jt - jn
        if samples == 0:
            x3 = jn * w_dot + n_hat
            theta2 = par[P_A23, j] * (nd - n_hat)
            theta3 = par[P_A32, j] * omega_d[j] + par[P_A33, j] * x3d
            u = (-par[P_D1, j] * e1 + -par[P_D2, j] * e2 - par[P_D3, j] * (x3 - x3d) + par[P_D2EN, j] * theta2
                 + par[P_D3EN, j] * theta3)
            if cfg[C_CORRECTION] != 0.0:
                u = u + par[P_CR, j] * (t_load + excess * w_dot)
        else:
            u = coef[0, j] * e1
            u += coef[1, j] * e2
            u += coef[2, j] * w_dot
            u += coef[3, j] * omegadot_d[j]
            u += coef[4, j] * n_hat
            u += coef[5, j] * nd
            u += coef[6, j] * omega_d[j]
            u += coef[7, j] * state[X3D_P, j]
            u += coef[8, j] * t_load
            u += coef[9, j] * state[TLOAD_P, j]
            u += coef[10, j] * (excess * w_dot)
            u += coef[11, j] * ((hs - state[HS_P, j]) * w_dot)
            u += coef[12, j] * (excess * state[OMEGADOT_P, j])
        out[j] = u
        # memory for the next step
        state[OMEGA_PP, j] = state[OMEGA_P, j]
        state[OMEGA_P, j] = omega[j]
        state[OMEGADOT_P, j] = w_dot
        state[HS_P, j] = hs
        state[TLOAD_P, j] = t_load
        state[X3D_P, j] = x3d
    scal[S_SAMPLES] = min(samples + 1, 2)
    scal[S_FORCE_INTEGRAL] = integral
    scal[S_FORCE_HAT] = force_hat
    return True


@njit(cache=True, nogil=True)
def scale_clip(u: np.ndarray, scale: np.ndarray, out: np.ndarray) -> None:
    """``out = clip(u · scale, −1, 1)`` (``out`` may be float32): a normalised action without temporaries."""
    for j in range(u.shape[0]):
        v = u[j] * scale[j]
        out[j] = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
