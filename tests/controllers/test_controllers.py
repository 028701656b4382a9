"""The torque-split controller's pieces against the paper's equations: gains (3)–(9), correction unit (20),
recursion (23)/(24)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import fpgym  # noqa: F401
from fpgym.controllers.lq import PRINTED_GAINS, closed_loop_poles, rule9_weights, synthesize
from fpgym.controllers.torque_split import (
    TorqueSplitConfig,
    TorqueSplitController,
    friction_deflected_force,
    joint_torques_recursion,
)
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.robots.puma import PAPER_DRIVE, ROBOTS, make_robot

D = PAPER_DRIVE


def test_synthesized_gains_reproduce_the_printed_feedback() -> None:
    g = synthesize(D)
    assert g.d_lambda[0] == pytest.approx(PRINTED_GAINS.d_lambda[0], rel=1e-4)  # 1.224e3
    assert g.d_lambda[1] == pytest.approx(PRINTED_GAINS.d_lambda[1], rel=1e-3)  # 0.1
    assert g.d_lambda[2] == pytest.approx(1.81, abs=1e-3)  # printed 1.8: the rounded edge of the LQ set


@pytest.mark.parametrize("eps", [(5e-3, 85.5, np.inf), (2e-3, 10.0, 1.0), (1e-2, 100.0, 0.1)])
def test_structural_identities_and_stability(eps: tuple[float, float, float]) -> None:
    """docs/torque_split.md, "LQ synthesis": Den is fixed by Dλ and the plant, for any diagonal weights; the loop is
    stable."""
    g = synthesize(D, eps_max=eps, u_max=10.0)
    phi, psi = rule9_weights(eps, (10.0,))
    d1, d2, d3 = g.d_lambda
    assert d1 == pytest.approx(np.sqrt(phi[0, 0] / psi[0, 0]), rel=1e-6)
    rho = D.resistance / (D.torque_const * D.amp_gain)
    assert g.d_en[1] == pytest.approx(-D.rotor_inertia * (d3 + rho), rel=1e-6)
    assert g.d_en[2] == pytest.approx(-D.inductance / (D.torque_const * D.amp_gain), rel=1e-6)
    assert g.d_en[0] == pytest.approx(-D.gear * (d2 + D.back_emf_const / D.amp_gain), rel=1e-6)
    assert (closed_loop_poles(D, g).real < 0).all()


def test_printed_signs_are_opposite_to_the_lq_design() -> None:
    """docs/torque_split.md, "Inconsistencies in the paper": the printed D2en, D3en are positive; the LQ formula gives
    negative values."""
    g = synthesize(D)
    assert PRINTED_GAINS.d_en[1] > 0 > g.d_en[1] and PRINTED_GAINS.d_en[2] > 0 > g.d_en[2]
    assert abs(g.d_en[2]) == pytest.approx(PRINTED_GAINS.d_en[2])  # |D3en| = L/(km ku) = 2e-3 reproduced
    assert abs(g.d_en[1]) == pytest.approx(
        2.0e-4, rel=0.01
    )  # printed 4e-4: not reproducible (docs/torque_split.md, "What LQ reproduces")


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_recursion_23_equals_jacobian_transpose(robot: str) -> None:
    params = make_robot(robot)
    model = build_pinocchio(params)
    data = model.createData()
    fid = model.getFrameId(TOOL_FRAME)
    placements = [params.mount * params.joints[0].placement] + [j.placement for j in params.joints[1:]]
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 6)
        f, mom = rng.normal(0, 50, 3), rng.normal(0, 5, 3)
        tau = joint_torques_recursion(placements, params.tool, q, f, mom)
        pin.framesForwardKinematics(model, data, q)
        rot = data.oMf[fid].rotation
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.allclose(tau, jac.T @ np.r_[rot @ f, rot @ mom], atol=1e-10)
    ctrl = TorqueSplitController(params, 1e-3)
    for _ in range(20):  # the controller's base-frame evaluation of the same recursion (no moment)
        q, v = rng.uniform(-np.pi, np.pi, 6), rng.normal(0, 0.1, 3)
        pin.framesForwardKinematics(model, data, q)
        rot = data.oMf[fid].rotation
        f_world = friction_deflected_force(80.0, 0.12, v)
        expected = joint_torques_recursion(placements, params.tool, q, rot.T @ f_world, np.zeros(3))
        assert np.allclose(ctrl.desired_joint_torques(q, 80.0, 0.12, v), expected, atol=1e-10)


def test_friction_deflection_eq24() -> None:
    f = friction_deflected_force(100.0, 0.12, np.array([0.0, -0.2, 0.0]))
    assert np.linalg.norm(f) == pytest.approx(100.72, abs=0.01)
    assert np.degrees(np.arctan2(np.hypot(f[0], f[1]), -f[2])) == pytest.approx(6.84, abs=0.01)
    assert f[1] < 0  # along the motion (atan2): flips on the return stroke


def test_expert_desired_torques_equal_the_env_reference() -> None:
    env = gym.make("fpgym/PumaPolish-v0")
    base = env.unwrapped
    ctrl = TorqueSplitController(base.robot, base.control_dt)
    ref = base.interface.reference
    for k in (0, 700, 2000, 4100, ref.steps):
        tau = ctrl.desired_joint_torques(ref.q[k], ref.force_n[k], base.task.spec.friction, ref.v[k])
        assert np.allclose(tau, ref.tau_ext[k], atol=1e-9)


def test_correction_unit_makes_the_loaded_drives_follow_the_nominal_model() -> None:
    """(20) with the controller's model equal to the plant: under an arbitrary input U(t) every joint of the arm
    (free motion, gravity, coupling, friction) moves like the nominal drive (19), n* = 0 (Jn: the default)."""
    env = gym.make("fpgym/PumaPolish-v0", contact=False, control_dt=2e-4, timestep=1e-4, duration_s=1.0, ramp_s=0.0)
    base = env.unwrapped
    ctrl = TorqueSplitController(base.robot, base.control_dt, TorqueSplitConfig(variant="lq"))
    jn = ctrl.jn
    obs, _ = env.reset(seed=0)
    # an input that keeps every motor turning one way: Coulomb stiction at standstill is outside (19)
    # (docs/torque_split.md, "Correction unit": 0.4 % error with velocity reversals even in the ideal check)
    u_of_t = lambda t: 0.01 * (1.0 + np.sin(2 * np.pi * np.array([1.0, 1.5, 2.0, 2.5, 3.0, 3.5]) * t))  # noqa: E731 [V]
    dt, steps = base.control_dt, 1500
    omega = np.zeros((steps + 1, 6))
    u_max = np.array([d.u_max for d in base.robot.drives])
    for k in range(steps):
        q, w, i = obs[0:6], obs[6:12], obs[12:18]
        omega[k] = w
        u_tilde = ctrl.correction_only(u_of_t(k * dt), q, w, i)
        obs, _, terminated, truncated, info = env.step((u_tilde / u_max).astype(np.float32))
        assert not truncated
    omega[steps] = obs[6:12]
    # nominal drive (19), n* = 0:  L J ω'' + R J ω' + kc km ω = km ku U(t) (zero-order hold)
    j, L, R, km, kc, ku = jn, D.inductance, D.resistance, D.torque_const, D.back_emf_const, D.amp_gain

    def rhs(t, x):
        w, wd = x[:6], x[6:]
        u = u_of_t(np.floor(t / dt + 1e-9) * dt)
        return np.r_[wd, (km * ku * u - R * j * wd - kc * km * w) / (L * j)]

    t_eval = np.arange(steps + 1) * dt
    nominal = solve_ivp(rhs, (0, t_eval[-1]), np.zeros(12), t_eval=t_eval, max_step=dt / 4, rtol=1e-8).y[:6].T
    errs = []
    for joint in range(6):
        scale = np.abs(nominal[:, joint]).max()
        err = np.abs(omega[:, joint] - nominal[:, joint]).max() / scale
        errs.append(err)
    assert max(errs) < 0.02, f"relative errors {np.round(errs, 3)}"


@pytest.mark.parametrize(
    "options",
    [
        dict(variant="ours"),
        dict(variant="lq"),
        dict(variant="ours", correction=False),
        dict(variant="lq", jerk_term=False),
        dict(variant="ours", accel_order=1, friction_sign="measured"),
    ],
)
def test_fused_law_equals_the_step_by_step_law(options: dict) -> None:
    """The nominal variants' law (16) + correction unit (20) as one linear map gives the step-by-step numbers."""
    robot = make_robot("paper")
    fused = TorqueSplitController(robot, 1e-3, TorqueSplitConfig(**options))
    plain = TorqueSplitController(robot, 1e-3, TorqueSplitConfig(**options))
    plain.fused = False
    rng = np.random.default_rng(0)
    q0 = np.asarray(robot.ik_seed, dtype=float)
    for k in range(40):
        q = q0 + 0.05 * np.sin(0.1 * k + np.arange(6))
        args = (
            q,
            30.0 * rng.standard_normal(6),
            2.0 * rng.standard_normal(6),
            q + 1e-3 * rng.standard_normal(6),
            30.0 * rng.standard_normal(6),
            500.0 * rng.standard_normal(6),
            5.0 * rng.standard_normal(6),
            100.0,
        )
        a, b = fused(*args), plain(*args)
        assert np.allclose(a, b, rtol=1e-10, atol=1e-9 * np.abs(b).max()), (k, a, b)
    assert fused.force_integral == pytest.approx(plain.force_integral, rel=1e-12)
    assert not np.allclose(fused(*args), 1.01 * plain(*args), rtol=1e-10, atol=0.0)  # the comparison can fail
