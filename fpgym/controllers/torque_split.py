"""The torque-split force/position controller of Filaretov & Zuev (2013) for DC-motor-driven joints.

Per joint (motor side, vectorised over the joints; the theory is in ``docs/torque_split.md``):

* **Self-adjusting correction unit (20)**: turns the loaded drive (18) — rotor J plus the link's diagonal
  inertia H* = H/ri², Coriolis h*, coupling and gravity M*, Coulomb Mdf, viscous kv — into the nominal drive (19)
  with inertia Jn. Solved in closed form with the torque-rate formula of the sensorless estimate (a
  finite-difference torque rate makes (20) an algebraic loop of gain c = 1 − Jt/Jn, unstable once |c| > 1;
  ``docs/torque_split.md``, "Correction unit"):

      ku Ũ = ku U + (R/km)·[T_load + (Jt − Jn)·ω'] + (L/km)·[Ṫ_load + Ḣ*·ω' + (Jt − Jn)·ω''],
      T_load = (kv + h*)ω + M* + Mdf          (the ω'' term only with ``jerk_term``)

  (the contact torque n* drops out of the formula: the plant then reacts to it like the nominal motor).
* **Sensorless external torque**: ``n̂* = km I − (J + H*) ω' − (kv + h*) ω − M* − Mdf`` (``docs/torque_split.md``,
  "Sensorless torque estimate").
* **Force/position law**: ``U = −D1λ ε1 − D2λ ε2 − D3λ ε3 + D2en Θ2 + D3en Θ3`` (eqs. 15/8;
  ``docs/torque_split.md``, "The laws and the variants"), with
  - variant ``"paper"``: the law (22) as published — ε3 on the real motor torque km·I against
    ``x3d = (J+H*) ωd' + (kv+h*) ωd + n*d + M* + Mdf`` — and the printed gains and signs;
  - variant ``"lq"``: the law (16) on the nominal drive, i.e. with the nominal current
    ``km In = km I − (Jt − Jn) ω' − T_load`` — and gains synthesised by the LQ method with consistent signs;
  - variant ``"ours"`` (not the paper's): ``"lq"`` plus a hybrid correction for rigid contact — the surface-
    normal component is removed from the motion errors (``J⁻¹ S J``, S = diag(1,1,0,1,1,1) in world axes) and
    an integral of the current-based normal-force error is added to the desired joint torques through
    ``Jᵀ e_z``; the normal force F̂ is the least-squares fit of ``ri n̂* = F̂·J_vᵀ f_unit`` (f_unit: eq. 24 per
    newton). Without it the position loop pins the tool at the planned height and the force
    is left to a neutral current integrator (``docs/torque_split.md``, "Rigid contact"). Given a measured normal
    force (``force_measured_n``, e.g. a wrist sensor's; not in [FZ]), the loop runs on it instead of F̂, with
    optional contact gating and anti-windup of the integral (``contact_gate_n``, ``force_integral_max_ns``).
* **Desired joint torques**: recursion (23) from the end-effector wrench, the force tilted by the friction
  angle (24) with the direction of motion from atan2 of the tool velocity (``docs/torque_split.md``, "Desired joint
  torques").

The controller reads only what the paper measures: joint angles (encoders), motor speeds (tachometers) and
armature currents; motor accelerations are backward differences of the speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from fpgym.controllers import torque_split_kernel as _kn
from fpgym.controllers.lq import PRINTED_GAINS, DriveGains, synthesize
from fpgym.robots.kinematics import LWA
from fpgym.robots.model import Pose, RobotParams
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

VARIANTS = ("paper", "lq", "ours")
BACKENDS = ("compiled", "numpy")


def friction_deflected_force(force_n: float, friction: float, velocity: np.ndarray, eps: float = 1e-3) -> np.ndarray:
    """Eq. (24): force the tool must exert on a horizontal surface [N, world axes]: ``F`` into the surface (−z)
    plus ``ζ F`` along the motion, ``f_t = ζ F v/√(|v|² + ε²)`` (atan2 direction; ε regularises standstill)."""
    vx, vy, vz = (float(x) for x in velocity)
    k = friction * force_n / math.sqrt(vx * vx + vy * vy + vz * vz + eps * eps)
    return np.array([k * vx, k * vy, -force_n])


def joint_torques_recursion(
    placements: list[Pose], tool: Pose, q: np.ndarray, force_tool: np.ndarray, moment_tool: np.ndarray
) -> np.ndarray:
    """Recursion (23): joint torques that make the tool exert ``(force, moment)`` (given in the tool frame).

    ``f_i = iR_{i+1} f_{i+1}``, ``n_i = iR_{i+1} n_{i+1} + ip_{i+1} × f_i``, ``τ_i = n_i · z_i`` (revolute), with
    the frames of the joints (their z axes the joint axes) — Craig's modified-DH form when the placements come
    from a modified-DH table; any placement is handled the same way.

    Args:
        placements: joint frame i in joint frame i−1 at zero angle (joint 1 in the base), as ``RobotParams``.
        tool: the tool frame in the last joint frame.
        q: joint angles [rad].
        force_tool, moment_tool: the wrench exerted BY the tool ON the environment, tool frame [N, N·m].
    """
    n = len(placements)
    # local transforms: joint i frame (after rotation q_i) -> next frame
    rots, poss = [], []
    for k in range(n):
        c, s = np.cos(q[k]), np.sin(q[k])
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        nxt = placements[k + 1] if k + 1 < n else tool
        rots.append(rz @ nxt.rot)
        poss.append(rz @ nxt.pos)
    f, m = np.asarray(force_tool, float), np.asarray(moment_tool, float)
    tau = np.zeros(n)
    for k in range(n - 1, -1, -1):
        f = rots[k] @ f
        m = rots[k] @ m + np.cross(poss[k], f)
        tau[k] = m[2]
    return tau


@dataclass(frozen=True)
class TorqueSplitConfig:
    """Options of :class:`TorqueSplitController`.

    Attributes:
        variant: ``"paper"``, ``"lq"`` or ``"ours"`` (module docstring).
        gains: drive gains; ``None`` → printed gains for ``"paper"``, synthesised LQ gains otherwise.
        nominal_inertia: Jn of the nominal drive (19) [kg·m²]: ``"rotor"`` → the rotor's J ([FZ]: "usually
            Jn = J"); ``"work_pose"`` → J plus the link inertia H*/ri² at the robot's work pose (``ik_seed``), so
            the correction unit's positive acceleration feedback (gain 1 − Jn/Jt) stays small — with Jn = J it
            is 0.7 on joint 1 and the sampled loop is unstable; or numbers.
        force_ki: ``"ours"``: integral gain of the normal-force loop [1/s] (Δf = ki ∫(F_d − F̂) dt).
        force_kp: ``"ours"``: proportional gain of the normal-force loop [-].
        contact_gate_n: ``"ours"``: the force integral moves only while the normal force the loop runs on is at
            or above this [N] (contact gating: no wind-up while the tool is still in the air; ``-inf``: always).
        force_integral_max_ns: ``"ours"``: anti-windup — the force integral is held within ± this [N·s].
        free_integral_max_ns: ``"ours"``: anti-windup out of contact — while the normal force the loop runs on is
            below ``contact_n`` the integral is held within ± this [N·s] (what the tool may wind up in the air
            before it touches: the impact), and is free once in contact (a genuine drift is not capped).
        contact_n: ``"ours"``: the normal force from which the tool counts as in contact [N] (for
            ``free_integral_max_ns``).
        saturation_hold: ``"ours"``: conditional integration on the drives' limits — after a step where a
            drive's amplifier input Ũ reached its limit ±u_max the integral does not grow in magnitude (Åström &
            Hägglund 2006, *Advanced PID Control*, §3.5, "Integrator windup").
        coulomb_speed: motor speed over which the model's Coulomb friction reaches ±Mdf, tanh(ω/this) [rad/s].
        correction: apply the self-adjusting correction unit (20) (``False``: the law alone).
        jerk_term: keep ``L (Jt − Jn) ω''`` in (20) (the paper drops it: "the component with ω'' can be
            disregarded"; without it the excess inertia is compensated only below the electrical bandwidth).
        accel_order: order of the backward difference that estimates ω' from the tachometer (1 or 2).
        friction_sign: direction of the modelled Coulomb torque: ``"measured"`` (sign of ω) or ``"desired"``
            (sign of ω_d).
        backend: ``"compiled"`` — the nominal variants' per-step numerics as one numba kernel
            (:mod:`fpgym.controllers.torque_split_kernel`, a few µs per step) — or ``"numpy"``, the reference
            implementation it is tested against (to 1e-12 over whole episodes). ``"paper"`` always runs on NumPy.
    """

    variant: str = "ours"
    gains: DriveGains | None = None
    nominal_inertia: str | float | tuple[float, ...] = "work_pose"
    force_ki: float = 20.0
    force_kp: float = 0.0
    contact_gate_n: float = -math.inf
    force_integral_max_ns: float = math.inf
    free_integral_max_ns: float = math.inf
    contact_n: float = 1.0
    saturation_hold: bool = False
    coulomb_speed: float = 0.1
    friction_sign: str = "desired"
    accel_order: int = 2
    correction: bool = True
    jerk_term: bool = True
    backend: str = "compiled"


class TorqueSplitController:
    """The controller for one arm (state + reference in, amplifier inputs Ũ [V] out).

    Args:
        robot: the controller's model of the robot (it may differ from the plant).
        control_dt: control period [s] (for the backward differences and the force integral).
        config: the variant and its options.
    """

    def __init__(self, robot: RobotParams, control_dt: float, config: TorqueSplitConfig = TorqueSplitConfig()) -> None:
        if config.variant not in VARIANTS:
            raise ValueError(f"unknown variant {config.variant!r}; choose one of {VARIANTS}")
        if config.backend not in BACKENDS:
            raise ValueError(f"unknown backend {config.backend!r}; choose one of {BACKENDS}")
        self.config = config
        self.robot = robot
        self.dt = float(control_dt)
        drives = robot.drives
        arr = lambda f: np.array([f(d) for d in drives], dtype=float)  # noqa: E731
        self.ri, self.km, self.kc = (
            arr(lambda d: d.gear),
            arr(lambda d: d.torque_const),
            arr(lambda d: d.back_emf_const),
        )
        self.ku, self.L, self.R = arr(lambda d: d.amp_gain), arr(lambda d: d.inductance), arr(lambda d: d.resistance)
        self.J, self.kv, self.mdf = arr(lambda d: d.rotor_inertia), arr(lambda d: d.viscous), arr(lambda d: d.coulomb)
        self.u_max = arr(lambda d: d.u_max)  # the amplifier inputs' limits [V] (conditional integration)
        self.model = build_pinocchio(robot)
        self.data = self.model.createData()
        if config.nominal_inertia == "rotor":
            self.jn = self.J.copy()
        elif config.nominal_inertia == "work_pose":
            mass = pin.crba(self.model, self.data, np.asarray(robot.ik_seed, dtype=float))
            self.jn = self.J + (np.diag(mass) - self.model.armature) / self.ri**2
        else:
            self.jn = np.broadcast_to(np.asarray(config.nominal_inertia, dtype=float), self.J.shape).copy()
        if config.gains is not None:
            gains = [config.gains] * len(drives)
        elif config.variant == "paper":
            gains = [PRINTED_GAINS] * len(drives)
        else:
            gains = [synthesize(d, inertia=jn) for d, jn in zip(drives, self.jn)]
        self.gains = gains
        self.d1, self.d2, self.d3 = (np.array([g.d_lambda[i] for g in gains]) for i in range(3))
        self.d2en, self.d3en = (np.array([g.d_en[i] for g in gains]) for i in (1, 2))
        self.fid = self.model.getFrameId(TOOL_FRAME)
        self.placements = [robot.mount * robot.joints[0].placement] + [j.placement for j in robot.joints[1:]]
        self._inv_ri, self._inv_ri2 = 1.0 / self.ri, 1.0 / self.ri**2
        self._armature = np.array(self.model.armature)
        # eq. (11) coefficients (a23 of the rotor for the printed law (22), of the nominal drive for (16))
        self._a32, self._a33 = -self.km * self.kc / self.L, -self.R / self.L
        self._a23_rotor, self._a23_nominal = 1.0 / self.J, 1.0 / self.jn
        self._ez = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # the force-controlled world axis: S = I − e_z e_zᵀ
        self._down = np.array([0.0, 0.0, -1.0])
        self._inv_coulomb_speed = 1.0 / config.coulomb_speed
        # correction unit (20): (R/km)/ku on the torque, (L/km)/(ku·dt) on its backward difference
        self._corr_r, self._corr_l = self.R / (self.km * self.ku), self.L / (self.km * self.ku * self.dt)
        self._neg_d1, self._neg_d2 = -self.d1, -self.d2
        self._law = self._nominal_law_matrix()
        self.fused = True  # False: the step-by-step law and correction (the reference the fused map is tested on)
        self.compiled = config.backend == "compiled" and config.variant != "paper"
        self._buffers = self._kernel_buffers() if self.compiled else None
        self.reset()

    _SIGNALS = (
        "e1",
        "e2",
        "omegadot",
        "omegadot_d",
        "n_hat",
        "nd",
        "omega_d",
        "x3d_prev",
        "t_load",
        "t_load_prev",
        "excess*omegadot",
        "dhs*omegadot",
        "excess*omegadot_prev",
    )

    def _nominal_law_coefficients(self) -> np.ndarray:
        """Law (16) and the correction unit (20) of the nominal variants as one linear map, for every step but
        the first: ``Ũ = Σ_i c_i ∘ s_i`` with the signals ``s_i`` of :attr:`_SIGNALS` (6 each), returned as the
        13 × n coefficient rows ``c_i``. Expanding ``ε3 = x3 − x3d`` (x3 = Jn ω' + n̂*, x3d = Jn ωd' + n*d),
        ``Θ2 = a23 (n*d − n̂*)``, ``Θ3 = a32 ωd + a33 x3d − (x3d − x3d⁻)/dt`` and the correction
        ``(R/km)/ku [T + (Jt − Jn) ω'] + (L/km)/(ku dt) [ΔT + ΔH* ω' + (Jt − Jn) Δω']`` gives the coefficients
        below; ``tests/controllers/test_controllers.py`` holds the map against the step-by-step form
        (:meth:`_nominal_law`
        with :meth:`_correct`, ``fused = False``) for every option."""
        d1, d2, d3, d2en, d3en, jn, dt = self.d1, self.d2, self.d3, self.d2en, self.d3en, self.jn, self.dt
        a23, a32, a33 = self._a23_nominal, self._a32, self._a33
        cr, cl = (self._corr_r, self._corr_l) if self.config.correction else (0.0 * self.R, 0.0 * self.R)
        jerk = cl if self.config.jerk_term else 0.0 * cl
        k33 = d3en * (a33 - 1.0 / dt)
        coef = [
            -d1,
            -d2,
            -d3 * jn,
            d3 * jn + k33 * jn,
            -(d3 + d2en * a23),
            d3 + d2en * a23 + k33,
            d3en * a32,
            d3en / dt,
            cr + cl,
            -cl,
            cr + jerk,
            cl,
            -jerk,
        ]
        assert len(coef) == len(self._SIGNALS)
        n = len(self.J)
        return np.array([np.broadcast_to(c, (n,)) for c in coef], dtype=float)

    def _nominal_law_matrix(self) -> np.ndarray:
        """:meth:`_nominal_law_coefficients` as a block-diagonal matrix, ``Ũ = A · concat(signals)`` — 2 numpy
        calls instead of ~30 on 6-vectors (the NumPy path)."""
        coef = self._nominal_law_coefficients()
        n = len(self.J)
        law = np.zeros((n, n * len(coef)))
        for i, c in enumerate(coef):
            law[:, i * n : (i + 1) * n] = np.diag(c)
        return law

    def _kernel_buffers(self) -> Any:
        """The compiled kernel's constants and memory
        (:class:`~fpgym.controllers.torque_split_kernel.KernelBuffers`)."""
        kn = _kn
        cfg = self.config
        n = len(self.J)
        params = np.zeros((kn.N_PARAMS, n))
        rows = {
            kn.P_RI: self.ri,
            kn.P_INV_RI: self._inv_ri,
            kn.P_INV_RI2: self._inv_ri2,
            kn.P_KM: self.km,
            kn.P_J: self.J,
            kn.P_KV: self.kv,
            kn.P_MDF: self.mdf,
            kn.P_ARM: self._armature,
            kn.P_JN: self.jn,
            kn.P_D1: self.d1,
            kn.P_D2: self.d2,
            kn.P_D3: self.d3,
            kn.P_D2EN: self.d2en,
            kn.P_D3EN: self.d3en,
            kn.P_A23: self._a23_nominal,
            kn.P_A32: self._a32,
            kn.P_A33: self._a33,
            kn.P_CR: self._corr_r,
            kn.P_UMAX: self.u_max,
        }
        for row, values in rows.items():
            params[row] = values
        value = {
            kn.C_DT: self.dt,
            kn.C_INV_CS: self._inv_coulomb_speed,
            kn.C_ACCEL_ORDER: 1.0 if cfg.accel_order == 1 else 2.0,
            kn.C_SIGN_MEASURED: 1.0 if cfg.friction_sign == "measured" else 0.0,
            kn.C_KI: cfg.force_ki,
            kn.C_KP: cfg.force_kp,
            kn.C_CORRECTION: 1.0 if cfg.correction else 0.0,
            kn.C_GATE: cfg.contact_gate_n,
            kn.C_INTEGRAL_MAX: cfg.force_integral_max_ns,
            kn.C_FREE_MAX: cfg.free_integral_max_ns,
            kn.C_CONTACT_N: cfg.contact_n,
            kn.C_SAT_HOLD: 1.0 if cfg.saturation_hold else 0.0,
        }
        config = np.array([value[c] for c in kn.CONFIG])
        geo = kn.geometry_table(self.model, self.fid)
        return kn.KernelBuffers.allocate(n, geo, params, self._nominal_law_coefficients(), config)

    def reset(self) -> None:
        """Clears the memory (backward differences, force integral)."""
        self._prev: dict[str, np.ndarray] | None = None
        self._force_integral = 0.0
        self._last: dict[str, np.ndarray | float] = {}
        b = self._buffers
        if b is not None:
            kn = _kn
            b.mem[kn.OMEGA_P :] = 0.0
            b.vals[kn.S_SAMPLES], b.vals[kn.S_FORCE_INTEGRAL], b.vals[kn.S_FORCE_HAT] = 0.0, 0.0, math.nan
            b.vals[kn.S_SATURATED] = 0.0
        self._saturated = False

    @property
    def force_integral(self) -> float:
        """``"ours"``: the force loop's integral ∫(F_d − F̂) dt [N·s]."""
        b = self._buffers
        return float(b.vals[_kn.S_FORCE_INTEGRAL]) if b is not None else self._force_integral

    @force_integral.setter
    def force_integral(self, value: float) -> None:
        if self._buffers is not None:
            self._buffers.vals[_kn.S_FORCE_INTEGRAL] = value
        else:
            self._force_integral = float(value)

    @property
    def force_hat_n(self) -> float:
        """``"ours"``: the last step's current-based normal force estimate F̂ [N] (nan where the force loop was off
        or before the first step)."""
        b = self._buffers
        if b is not None:
            return float(b.vals[_kn.S_FORCE_HAT])
        return float(self._last.get("force_hat_n", math.nan))

    @property
    def last(self) -> dict[str, np.ndarray | float]:
        """What the last call computed: the sensorless torque estimate n̂* (motor side) [N·m], the normal force
        estimate F̂ [N] (nan where the force loop is off), the motor accelerations ω' [rad/s²] (empty before the
        first call)."""
        b = self._buffers
        if b is None:
            return self._last
        kn = _kn
        if b.vals[kn.S_SAMPLES] == 0.0:
            return {}
        return {
            "n_hat": b.mem[kn.W_NHAT].copy(),
            "force_hat_n": float(b.vals[kn.S_FORCE_HAT]),
            "omegadot": b.mem[kn.W_OMEGADOT].copy(),
        }

    @last.setter
    def last(self, value: dict[str, np.ndarray | float]) -> None:
        self._last = value

    def desired_joint_torques(
        self, q_d: np.ndarray, force_n: float, friction: float, velocity: np.ndarray
    ) -> np.ndarray:
        """Recursion (23) with the friction-deflected force (24) at the reference configuration [N·m, joint side].

        In base-frame coordinates the recursion's rotations cancel: ``f_i = f``, ``n_i = n_{i+1} + (p_{i+1} − p_i) ×
        f``,
        so ``τ_i = z_i · ((p_tool − p_i) × f) = (z_i × (p_tool − p_i)) · f`` — the linear column of the geometric
        Jacobian dotted with the force. It is evaluated that way (one Pinocchio call); the literal recursion
        :func:`joint_torques_recursion` gives the same numbers (tested to 1e-10 N·m).
        """
        return self.joint_torques_for_force(q_d, friction_deflected_force(force_n, friction, velocity))

    def joint_offset_for(self, q_d: np.ndarray, offset_world: np.ndarray) -> np.ndarray:
        """The joint offset [rad] that moves the tool by ``offset_world`` (world axes) [m] at ``q_d`` and keeps its
        orientation, to first order: the least-squares solution of the model's whole (6 × n) frame Jacobian."""
        jac = pin.computeFrameJacobian(self.model, self.data, q_d, self.fid, LWA)
        twist = np.concatenate([offset_world, np.zeros(3)])
        return np.linalg.lstsq(jac, twist, rcond=None)[0]

    def joint_torques_for_force(self, q_d: np.ndarray, force_world: np.ndarray) -> np.ndarray:
        """:meth:`desired_joint_torques` for a given tool force (world axes) [N·m]."""
        jac = pin.computeFrameJacobian(self.model, self.data, q_d, self.fid, LWA)
        return jac[:3].T @ force_world

    def _model_terms(
        self,
        q: np.ndarray,
        omega: np.ndarray,
        current: np.ndarray,
        coupling_accel: np.ndarray | None,
        omega_sign: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """Motor acceleration estimate and the controller model's load terms (motor side): ``docs/torque_split.md``,
        "Loaded joint" and "Sensorless torque estimate"."""
        cfg, m, d, dt, prev = self.config, self.model, self.data, self.dt, self._prev
        if prev is None:
            omegadot = np.zeros_like(omega)
        elif prev["omega2"] is None or cfg.accel_order == 1:
            omegadot = (omega - prev["omega"]) / dt
        else:  # second-order backward difference: the derivative at the current sample, not half a sample back
            omegadot = (3.0 * omega - 4.0 * prev["omega"] + prev["omega2"]) * (0.5 / dt)
        inv_ri = self._inv_ri
        qd = omega * inv_ri
        qdd_c = omegadot * inv_ri if coupling_accel is None else coupling_accel
        # diagonal inertia H, diagonal Coriolis h, coupling + gravity M (joint side), eq. (17); crba and rnea
        # include the reflected rotor inertia ri² J (model.armature) on the diagonal. rnea − H·qdd_c is
        # h·qd + M, which is all the load needs; h alone (the Coriolis matrix) only for the printed law (22).
        m_diag = pin.crba(m, d, q).diagonal()
        hs = (m_diag - self._armature) * self._inv_ri2  # H* (the links' diagonal inertia H, motor side)
        load = (pin.rnea(m, d, q, qd, qdd_c) - m_diag * qdd_c) * inv_ri  # h*·ω + M*
        jt = self.J + hs
        t_load = self.kv * omega + load + self.mdf * np.tanh(omega_sign * self._inv_coulomb_speed)
        n_hat = self.km * current - jt * omegadot - t_load  # docs/torque_split.md, "Sensorless torque estimate"
        terms = {"omegadot": omegadot, "hs": hs, "jt": jt, "t_load": t_load, "n_hat": n_hat}
        if cfg.variant == "paper":
            hcs = pin.computeCoriolisMatrix(m, d, q, qd).diagonal() * self._inv_ri2
            terms.update(hcs=hcs, ms=load - hcs * omega)
        return terms

    def _correct(self, u: np.ndarray, t: dict[str, np.ndarray]) -> np.ndarray:
        """Correction unit (20) in closed form (module docstring): U of the nominal drive → Ũ of the loaded one."""
        if not self.config.correction:
            return u
        prev, omegadot = self._prev, t["omegadot"]
        excess = t["jt"] - self.jn
        u_tilde = u + self._corr_r * (t["t_load"] + excess * omegadot)
        if prev is None:
            return u_tilde
        # (L/km)/ku · [Ṫ_load + Ḣ*·ω' + (Jt − Jn)·ω''], the rates as backward differences (× dt in _corr_l)
        rate = (t["t_load"] - prev["t_load"]) + (t["hs"] - prev["hs"]) * omegadot
        if self.config.jerk_term:
            rate += excess * (omegadot - prev["omegadot"])
        return u_tilde + self._corr_l * rate

    def _remember(self, omega: np.ndarray, t: dict[str, np.ndarray], **extra: np.ndarray) -> None:
        prev = self._prev
        self._prev = {
            "omega": omega.copy(),
            "omega2": None if prev is None else prev["omega"],
            "omegadot": t["omegadot"],
            "hs": t["hs"],
            "ms": t.get("ms"),
            "t_load": t["t_load"],
            **extra,
        }

    def correction_only(self, u: np.ndarray, q: np.ndarray, omega: np.ndarray, current: np.ndarray) -> np.ndarray:
        """The correction unit alone: Ũ that makes the loaded drives follow the nominal drive (19) under the
        input ``u`` [V] (coupling from the measured accelerations)."""
        t = self._model_terms(q, omega, current, None, omega)
        out = self._correct(np.asarray(u, dtype=float), t)
        self._remember(omega, t)
        return out

    def __call__(
        self,
        q: np.ndarray,
        omega: np.ndarray,
        current: np.ndarray,
        q_d: np.ndarray,
        omega_d: np.ndarray,
        omegadot_d: np.ndarray,
        tau_ext_d: np.ndarray,
        force_d_n: float,
        force_direction: np.ndarray | None = None,
        force_control: bool = True,
        out: np.ndarray | None = None,
        force_measured_n: float = math.nan,
    ) -> np.ndarray:
        """Amplifier inputs Ũ [V].

        Args:
            q: joint angles α [rad] (encoders).
            omega: motor speeds ω [rad/s] (tachometers).
            current: armature currents I [A].
            q_d, omega_d, omegadot_d: desired α, ω, ω' [rad, rad/s, rad/s²].
            tau_ext_d: desired joint external torques n_d, joint side [N·m].
            force_d_n: desired normal force [N] (``"ours"``' force loop; ignored by the paper's variants).
            force_direction: ``"ours"``: the force the tool exerts per newton of normal force, world axes
                (eq. 24 with F = 1; default straight down).
            force_control: ``False`` in position-only tasks (no surface): ``"ours"`` then acts as ``"lq"``.
            out: where to write Ũ (a float64 array of n); default a new array.
            force_measured_n: ``"ours"``: a measured normal force [N] (a wrist sensor's) for the force loop to run
                on instead of the current-based estimate F̂; nan (default): the estimate.
        """
        if self.compiled:
            return self._compiled_call(
                q,
                omega,
                current,
                q_d,
                omega_d,
                omegadot_d,
                tau_ext_d,
                force_d_n,
                force_direction,
                force_control,
                out,
                force_measured_n,
            )
        u_tilde = self._numpy_call(
            q,
            omega,
            current,
            q_d,
            omega_d,
            omegadot_d,
            tau_ext_d,
            force_d_n,
            force_direction,
            force_control,
            force_measured_n,
        )
        if out is None:
            return u_tilde
        out[:] = u_tilde
        return out

    def _compiled_call(
        self,
        q: np.ndarray,
        omega: np.ndarray,
        current: np.ndarray,
        q_d: np.ndarray,
        omega_d: np.ndarray,
        omegadot_d: np.ndarray,
        tau_ext_d: np.ndarray,
        force_d_n: float,
        force_direction: np.ndarray | None,
        force_control: bool,
        out: np.ndarray | None,
        force_measured_n: float = math.nan,
    ) -> np.ndarray:
        """:meth:`__call__` on the compiled kernel (its inputs packed, then :meth:`step_packed`)."""
        x, n = self._buffers.x, len(self.J)
        for k, part in enumerate((q, omega, current, q_d, omega_d, omegadot_d)):
            x[k * n : (k + 1) * n] = part
        return self.step_packed(
            x,
            np.asarray(tau_ext_d, dtype=float),
            force_d_n,
            force_direction,
            force_control,
            np.empty(n) if out is None else out,
            force_measured_n=force_measured_n,
        )

    def step_packed(
        self,
        x: np.ndarray,
        tau_ext_d: np.ndarray,
        force_d_n: float,
        force_direction: np.ndarray | None,
        force_control: bool,
        out: np.ndarray,
        scale: np.ndarray | None = None,
        action: np.ndarray | None = None,
        force_measured_n: float = math.nan,
    ) -> np.ndarray:
        """The compiled step on packed inputs ``x`` = α, ω, I, α_d, ω_d, ω_d' (n each, float64, contiguous: the
        PUMA observation's first 36 floats) — one kernel call, the controller model's rigid-body terms included
        (:mod:`fpgym.controllers.torque_split_kernel`). Writes Ũ [V] to ``out`` and, given ``scale`` (per joint)
        and ``action``, ``clip(Ũ·scale, −1, 1)`` to ``action``; returns ``out``. ``force_measured_n``: as in
        :meth:`__call__`."""
        b = self._buffers
        if b is None:
            raise RuntimeError("step_packed needs the compiled backend (a nominal variant)")
        force_on = force_control and self.config.variant == "ours"
        direction = self._down if force_direction is None else force_direction
        ok = _kn.nominal_step(
            x,
            tau_ext_d,
            float(force_d_n),
            direction,
            force_on,
            float(force_measured_n),
            b.geo,
            b.mem,
            b.vals,
            b.lu,
            b.scratch,
            out,
            b.no_scale if scale is None else scale,
            b.no_action if action is None else action,
        )
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix: the tool's Jacobian (a singular configuration)")
        return out

    def _numpy_call(
        self,
        q: np.ndarray,
        omega: np.ndarray,
        current: np.ndarray,
        q_d: np.ndarray,
        omega_d: np.ndarray,
        omegadot_d: np.ndarray,
        tau_ext_d: np.ndarray,
        force_d_n: float,
        force_direction: np.ndarray | None,
        force_control: bool,
        force_measured_n: float = math.nan,
    ) -> np.ndarray:
        """:meth:`__call__` on NumPy (the reference implementation)."""
        cfg, ri, km, dt, prev, inv_ri = self.config, self.ri, self.km, self.dt, self._prev, self._inv_ri
        sign = omega if cfg.friction_sign == "measured" else omega_d
        t = self._model_terms(q, omega, current, omegadot_d * inv_ri, sign)
        omegadot, jt, n_hat = t["omegadot"], t["jt"], t["n_hat"]

        nd = tau_ext_d * inv_ri  # n*d
        force_hat = math.nan
        if cfg.variant == "ours" and force_control:
            jac = pin.computeFrameJacobian(self.model, self.data, q, self.fid, LWA)
            # Normal force from the joint-torque estimates by least squares over the joints with the contact
            # wrench known up to its size: F·(unit force of eq. 24) at the TCP, so n = F·g, g = J_vᵀ f_unit.
            # (The full J⁻ᵀ n̂ has six unknowns for six noisy torques: measured e3 RMS 3.2 N against 2.3 N.)
            g = (self._down if force_direction is None else force_direction) @ jac[:3]
            force_hat = float(g @ (ri * n_hat)) / float(g @ g) if math.isnan(force_measured_n) else force_measured_n
            err = force_d_n - force_hat
            held = self._saturated and err * self.force_integral > 0.0  # conditional integration (the drives)
            if force_hat >= cfg.contact_gate_n and not held:  # contact gating, then anti-windup
                limit = cfg.force_integral_max_ns
                if force_hat < cfg.contact_n:  # out of contact: the approach's limit
                    limit = min(limit, cfg.free_integral_max_ns)
                self.force_integral = min(max(self.force_integral + dt * err, -limit), limit)
            df = cfg.force_ki * self.force_integral + cfg.force_kp * err
            jz_r = jac[2] * inv_ri  # J_z per motor radian
            nd = nd - jz_r * df  # more push along −z when the estimate is too small
            # J⁻¹ S J Δq with S = I − e_z e_zᵀ:  Δq − (J⁻¹ e_z)(J_z Δq)   (motor side for the speeds)
            jinv_ez = solve(jac, self._ez)
            dq, dw = q - q_d, omega - omega_d
            e1 = dq - jinv_ez * (jac[2] @ dq)
            e2 = dw - (ri * jinv_ez) * (jz_r @ dw)
        else:
            e1, e2 = q - q_d, omega - omega_d

        a32, a33 = self._a32, self._a33
        if cfg.variant == "paper":  # law (22) on the real motor torque, rotor-only a23
            hs, hcs, ms = t["hs"], t["hcs"], t["ms"]
            a23 = self._a23_rotor
            x3 = km * current
            fric_d = self.mdf * np.tanh(omega_d / cfg.coulomb_speed)
            x3d = jt * omegadot_d + (self.kv + hcs) * omega_d + nd + ms + fric_d
            rate = (lambda key, v: (v - prev[key]) / dt) if prev is not None else (lambda key, v: 0.0)
            x3d_dot = (rate("hs", hs) + hcs + self.kv) * omegadot_d + rate("nd", nd) + rate("ms", ms)
        else:  # law (16) on the nominal drive: nominal torque km·In = Jn ω' + n̂*
            x3d = self.jn * omegadot_d + nd
            if prev is not None and self.fused:  # law and correction as one linear map (_nominal_law_matrix)
                excess = jt - self.jn
                signals = (
                    e1,
                    e2,
                    omegadot,
                    omegadot_d,
                    n_hat,
                    nd,
                    omega_d,
                    prev["x3d"],
                    t["t_load"],
                    prev["t_load"],
                    excess * omegadot,
                    (t["hs"] - prev["hs"]) * omegadot,
                    excess * prev["omegadot"],
                )
                u_tilde = self._law @ np.concatenate(signals)
            else:
                u_tilde = self._correct(self._nominal_law(e1, e2, t, omegadot_d, omega_d, nd, x3d), t)
            self._remember(omega, t, nd=nd, x3d=x3d)
            self.last = {"n_hat": n_hat, "force_hat_n": force_hat, "omegadot": omegadot}
            self._saturated = cfg.saturation_hold and bool(np.any(np.abs(u_tilde) >= self.u_max))
            return u_tilde
        theta2 = a23 * (nd - n_hat)
        theta3 = a32 * omega_d + a33 * x3d - x3d_dot
        u = self._neg_d1 * e1 + self._neg_d2 * e2 - self.d3 * (x3 - x3d) + self.d2en * theta2 + self.d3en * theta3

        u_tilde = self._correct(u, t)
        self._saturated = cfg.saturation_hold and bool(np.any(np.abs(u_tilde) >= self.u_max))
        self._remember(omega, t, nd=nd, x3d=x3d)
        self.last = {"n_hat": n_hat, "force_hat_n": force_hat, "omegadot": omegadot}
        return u_tilde

    def _nominal_law(
        self,
        e1: np.ndarray,
        e2: np.ndarray,
        t: dict[str, np.ndarray],
        omegadot_d: np.ndarray,
        omega_d: np.ndarray,
        nd: np.ndarray,
        x3d: np.ndarray,
    ) -> np.ndarray:
        """Law (16) step by step (U before the correction unit), ``x3d_dot`` from the remembered x3d."""
        prev = self._prev
        x3 = self.jn * t["omegadot"] + t["n_hat"]
        x3d_dot = (x3d - prev["x3d"]) / self.dt if prev is not None else 0.0
        theta2 = self._a23_nominal * (nd - t["n_hat"])
        theta3 = self._a32 * omega_d + self._a33 * x3d - x3d_dot
        return self._neg_d1 * e1 + self._neg_d2 * e2 - self.d3 * (x3 - x3d) + self.d2en * theta2 + self.d3en * theta3


try:  # LAPACK's gesv without np.linalg.solve's Python wrapper (≈ 1 µs instead of 4 µs for 6 × 6; same numbers)
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:  # pragma: no cover - a numpy without the private module
    _solve1 = None


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for one square system; raises ``LinAlgError`` for a singular ``a`` (after
    numpy's "invalid value" warning from LAPACK)."""
    if _solve1 is not None:
        x = _solve1(a, b)
        if math.isfinite(x @ x):
            return x
    return np.linalg.solve(a, b)
