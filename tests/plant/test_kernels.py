"""The compiled per-step numerics against their NumPy references: the torque-split expert's kernel over whole
episodes (to 1e-12), the plant's and the PUMA interface's compiled passes, the IRB140 servos' setpoint
interpolation inside MuJoCo."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import ENV_IDS, per_id

import fpgym
from fpgym.controllers.torque_split import TorqueSplitConfig, TorqueSplitController
from fpgym.eval.runner import interface_kind
from fpgym.interfaces.puma_kernels import drive_observation, drive_signals
from fpgym.plant.kernels import drive_command, period_mean
from fpgym.registration import levels_of
from fpgym.robots.puma import make_robot

PUMA_IDS = [i for i in ENV_IDS if interface_kind(i) == "drives"]
"""The PUMA ids of the per-id checks (the newest version of each: the older ones share the kernels)."""


def _episode_difference(env_id: str, seed: int = 0, randomize: str = "none", **options) -> tuple[float, float, int]:
    """Runs one episode driven by the NumPy expert and evaluates the compiled expert on the same observations;
    returns the largest |ΔŨ| [V], the largest |Ũ| and the steps."""
    env = gym.make(env_id, randomize=randomize, wrist_sensor=options.get("force_feedback") == "wrist")
    reference = fpgym.make_expert(env, backend="numpy", **options)
    compiled = fpgym.make_expert(env, **options)
    assert compiled.controller.compiled and not reference.controller.compiled
    obs, _ = env.reset(seed=seed)
    worst = scale = 0.0
    steps = 0
    while True:
        action = reference(obs)
        compiled(obs)
        worst = max(worst, float(np.abs(reference._u - compiled._u).max()))
        scale = max(scale, float(np.abs(reference._u).max()))
        assert compiled.controller.force_integral == pytest.approx(reference.controller.force_integral, abs=1e-12)
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            return worst, scale, steps


@pytest.mark.parametrize("env_id", per_id(PUMA_IDS))
def test_compiled_expert_equals_the_reference_over_an_episode(env_id: str) -> None:
    """The compiled expert's amplifier inputs equal the NumPy reference's to 1e-12 V at every step of a whole
    episode (on the test level: the model mismatch keeps every term of the law busy)."""
    worst, scale, steps = _episode_difference(env_id, seed=1, randomize=levels_of(env_id)[-1])
    assert steps > 1000 and scale > 1e-3
    assert worst <= 1e-12, f"{env_id}: max |ΔŨ| = {worst:.3g} V"


OPTIONS = [
    dict(variant="lq"),
    dict(correction=False),
    dict(jerk_term=False),
    dict(accel_order=1, friction_sign="measured"),
    dict(force_kp=0.5),
    dict(privileged=True),
    dict(force_feedback="wrist"),
    dict(contact_gate_n=80.0, force_integral_max_ns=0.05),
    dict(force_feedback="wrist", free_integral_max_ns=0.02, contact_n=5.0, saturation_hold=True),
]
"""Every option of the compiled expert; the fast tier checks the first two (a whole episode each), the slow tier the
rest."""


@pytest.mark.parametrize(
    "options", [pytest.param(o, marks=() if k < 2 else pytest.mark.slow) for k, o in enumerate(OPTIONS)]
)
def test_compiled_expert_equals_the_reference_for_every_option(options: dict) -> None:
    worst, _, _ = _episode_difference("fpgym/PumaPolish-v0", seed=2, randomize="train", **options)
    assert worst <= 1e-12, f"{options}: max |ΔŨ| = {worst:.3g} V"


@pytest.mark.parametrize("env_id", per_id(PUMA_IDS))
def test_compiled_wrist_expert_equals_the_reference_over_an_episode(env_id: str) -> None:
    """The same with the force loop on the wrist reading (its gating and anti-windup), on every PUMA id."""
    worst, scale, steps = _episode_difference(env_id, seed=3, randomize=levels_of(env_id)[-1], force_feedback="wrist")
    assert steps > 1000 and scale > 1e-3
    assert worst <= 1e-12, f"{env_id}: max |ΔŨ| = {worst:.3g} V"


def test_the_comparison_sees_a_different_law() -> None:
    """The episode comparison can fail: another force gain differs by far more than the tolerance."""
    env = gym.make("fpgym/PumaPolish-v0")
    a, b = fpgym.make_expert(env, backend="numpy"), fpgym.make_expert(env, force_ki=21.0)
    obs, _ = env.reset(seed=0)
    diff = 0.0
    for _ in range(800):
        action = a(obs)
        b(obs)
        diff = max(diff, float(np.abs(a._u - b._u).max()))
        obs, *_ = env.step(action)
    assert diff > 1e-6


def test_compiled_controller_random_inputs_and_memory() -> None:
    """Away from any trajectory (random states), the compiled controller and the NumPy one agree step by step,
    including the first step (no memory), the force loop switching on and off, and after a reset."""
    robot = make_robot("paper")
    ref = TorqueSplitController(robot, 1e-3, TorqueSplitConfig(backend="numpy"))
    comp = TorqueSplitController(robot, 1e-3, TorqueSplitConfig())
    rng = np.random.default_rng(0)
    q0 = np.asarray(robot.ik_seed, dtype=float)
    for k in range(60):
        if k == 30:
            ref.reset()
            comp.reset()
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
        force_control = k % 7 != 3
        a = ref(*args, force_control=force_control)
        b = comp(*args, force_control=force_control)
        assert np.allclose(a, b, rtol=0.0, atol=1e-12 * max(1.0, np.abs(a).max())), (k, a - b)
        for key in ("n_hat", "omegadot"):
            assert np.allclose(ref.last[key], comp.last[key], rtol=1e-13, atol=1e-12)
        assert ref.force_integral == pytest.approx(comp.force_integral, abs=1e-12)


def test_compiled_controller_refuses_a_singular_jacobian() -> None:
    robot = make_robot("paper")
    comp = TorqueSplitController(robot, 1e-3, TorqueSplitConfig())
    q = np.zeros(6)  # the PUMA's zero pose: the wrist is singular (joints 4 and 6 aligned)
    with pytest.raises(np.linalg.LinAlgError):
        comp(q, np.zeros(6), np.zeros(6), q, np.zeros(6), np.zeros(6), np.zeros(6), 100.0)


def test_unknown_backend_is_refused() -> None:
    with pytest.raises(ValueError, match="backend"):
        TorqueSplitController(make_robot("paper"), 1e-3, TorqueSplitConfig(backend="cuda"))


# ------------------------------------------------------------------ plant kernels


def test_period_mean_equals_numpy() -> None:
    rng = np.random.default_rng(0)
    samples = rng.standard_normal((10, 3))
    samples[[2, 5, 6]] = 0.0
    samples[7, :2] = 0.0  # a contact with a force along z only still counts
    axis = np.array([0.1, -0.2, 0.97])
    axis /= np.linalg.norm(axis)
    out = np.zeros(4)
    steps = period_mean(samples, axis, out)
    mean = samples.sum(axis=0) / 10
    assert steps == int(np.count_nonzero(samples.any(axis=1))) == 7
    assert np.allclose(out[:3], mean, rtol=1e-14, atol=1e-16)
    assert out[3] == pytest.approx(-float(mean @ axis), rel=1e-13)
    assert period_mean(np.zeros((4, 3)), axis, out) == 0 and not out.any()


def test_drive_kernels_equal_numpy() -> None:
    rng = np.random.default_rng(1)
    qpos, qvel, gear, act = (rng.standard_normal(6) for _ in range(4))
    ref_row, wrench = rng.standard_normal(27), rng.standard_normal(6)
    out = np.empty(51)
    drive_observation(qpos, qvel, gear, act, ref_row, wrench, out)
    assert np.array_equal(out, np.concatenate((qpos, qvel * gear, act, ref_row, wrench)))
    out45 = np.empty(45)
    drive_observation(qpos, qvel, gear, act, ref_row, np.zeros(0), out45)
    assert np.array_equal(out45, out[:45])

    q, q_ref, tau_ref, action = (rng.standard_normal(6) for _ in range(4))
    force, contact_pos, tcp = (rng.standard_normal(3) for _ in range(3))
    xaxis, xanchor = rng.standard_normal((6, 3)), rng.standard_normal((6, 3))
    sig = np.empty((3, 6))
    err, tau_ext, torque_err = sig
    for contact_now, point in ((np.array([0.0, 0.0, 5.0]), contact_pos), (np.zeros(3), tcp)):
        sq = drive_signals(q, q_ref, force, 7, contact_now, contact_pos, tcp, xaxis, xanchor, tau_ref, action, sig)
        expected_tau = np.cross(xaxis, point - xanchor) @ force  # the joint torques of the force at that point
        assert np.allclose(err, np.degrees(q - q_ref), rtol=1e-15, atol=0.0)
        assert np.allclose(tau_ext, expected_tau, rtol=1e-14, atol=1e-15)
        assert np.array_equal(torque_err, tau_ext - tau_ref)
        assert sq == pytest.approx(float(action @ action), rel=1e-14)
    drive_signals(q, q_ref, force, 0, contact_now, contact_pos, tcp, xaxis, xanchor, tau_ref, action, sig)
    assert not tau_ext.any() and np.array_equal(torque_err, -tau_ref)

    command = np.array([-3.0, -1.0, -0.25, 0.0, 0.5, 7.0])
    vmax = np.arange(1.0, 7.0)
    clipped, ctrl = np.empty(6), np.empty(6)
    drive_command(command, vmax, clipped, ctrl)
    assert np.array_equal(clipped, np.clip(command, -1, 1)) and np.array_equal(ctrl, np.clip(command, -1, 1) * vmax)


def test_irb140_servo_setpoint_moves_linearly_over_the_period() -> None:
    """The IRB140's industrial interpolation now runs inside MuJoCo (integrator activation): in physics step k of
    a period the servo's setpoint is ``start + (k+1)/n · step`` (the old Python loop's sequence), and at the end
    of the period exactly the accepted target."""
    env = gym.make("fpgym/Irb140Polish-v0")
    env.reset(seed=0)
    plant = env.unwrapped.plant
    m, d = plant.model, plant.data
    start = plant.setpoint.copy()
    target = start + np.array([2e-3, -1e-3, 1.5e-3, 0.0, 1e-3, -2e-3])
    step = np.clip(target - start, -plant._max_step, plant._max_step)
    d.act[:6] = start
    d.ctrl[:] = step / plant._step_s
    n = plant.substeps
    for k in range(n):
        mujoco.mj_step(m, d)
        assert np.allclose(d.act[:6], start + (k + 1) / n * step, rtol=0.0, atol=1e-14), k
    # the actuator force of a step uses the setpoint at its end (actearly)
    mujoco.mj_forward(m, d)
    kp = m.actuator_gainprm[0, 0]
    assert kp > 0 and np.allclose(m.actuator_biasprm[:6, 1], -m.actuator_gainprm[:6, 0])
    plant.setpoint = start.copy()
    plant.command(target)
    assert np.allclose(plant.setpoint, start + step, rtol=0.0, atol=1e-15)
    assert np.allclose(d.act[:6], plant.setpoint, rtol=0.0, atol=1e-13)


@pytest.mark.parametrize("name", ["paper", "puma560"])
def test_kernel_rigid_body_terms_equal_pinocchio(name: str) -> None:
    """The compiled controller's own rigid-body recursion gives Pinocchio's diag M (crba, armature included),
    RNEA torques with gravity and the tool's local-world-aligned Jacobian, to 1e-12 (relative to their size)."""
    import pinocchio as pin

    from fpgym.controllers import torque_split_kernel as kn
    from fpgym.robots.kinematics import LWA
    from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio

    robot = make_robot(name)
    model = build_pinocchio(robot)
    data = model.createData()
    fid = model.getFrameId(TOOL_FRAME)
    geo = kn.geometry_table(model, fid)
    rng = np.random.default_rng(3)
    scratch, m_diag, tau, jac = np.zeros((6, 45)), np.zeros(6), np.zeros(6), np.zeros((6, 6))
    for _ in range(20):
        q, qd, qdd = rng.uniform(-2, 2, 6), rng.uniform(-3, 3, 6), rng.uniform(-20, 20, 6)
        kn.robot_terms(q, qd, qdd, geo, np.asarray(model.armature), scratch, m_diag, tau, jac, True)
        mass = pin.crba(model, data, q)
        ref_tau = pin.rnea(model, data, q, qd, qdd)
        ref_jac = pin.computeFrameJacobian(model, data, q, fid, LWA)
        assert np.allclose(m_diag, np.diag(mass), rtol=0.0, atol=1e-12 * np.abs(mass).max())
        assert np.allclose(tau, ref_tau, rtol=0.0, atol=1e-12 * np.abs(ref_tau).max())
        assert np.allclose(jac, ref_jac, rtol=0.0, atol=1e-12)
    assert not np.allclose(tau, pin.rnea(model, data, q, qd, 1.01 * qdd), rtol=0.0, atol=1e-6)  # it can fail


@pytest.mark.parametrize("wrist", [False, True])
@pytest.mark.parametrize("env_id", per_id(PUMA_IDS))
def test_the_fused_period_equals_measure_signals_observe(env_id: str, wrist: bool) -> None:
    """The PUMA interface's one-pass period (what ``env.step`` uses) gives what ``measure``, ``signals`` and
    ``observe`` give separately (the joint torques of the contact force from MuJoCo's joint axes and anchors
    against ``mj_applyFT``), in contact and out of it."""
    env = gym.make(env_id, wrist_sensor=wrist)
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=0)
    interface = env.unwrapped.interface
    checked = touching = 0
    k = 0
    while True:
        obs, _, terminated, truncated, _ = env.step(expert(obs))
        k += 1
        if terminated or truncated:
            break
        if k % 100:
            continue
        meas, signals, observed = interface.period(k)
        meas_b = interface.measure()
        signals_b, observed_b = interface.signals(k, meas_b), interface.observe(k)
        assert np.array_equal(observed, observed_b)
        assert meas.contact_steps == meas_b.contact_steps and meas.time_s == meas_b.time_s
        assert np.allclose(meas.force, meas_b.force, rtol=1e-14, atol=1e-12)
        assert meas.force_n == pytest.approx(meas_b.force_n, rel=1e-14, abs=1e-12)
        assert np.array_equal(meas.tcp_m, meas_b.tcp_m)
        for key in ("joint_err_deg", "tau_ext_nm", "torque_err_nm"):
            assert np.allclose(signals[key], signals_b[key], rtol=1e-12, atol=1e-10), key
        plant = interface.plant
        tau = np.zeros(plant.model.nv)
        if meas.contact_steps:  # MuJoCo's own joint torques of that force, at the contact point (the TCP if none)
            point = plant.contact_point() if plant.touching() else plant.tcp_position()
            mujoco.mj_applyFT(plant.model, plant.data, meas.force, np.zeros(3), point, plant.tool_body, tau)
        assert np.allclose(signals["tau_ext_nm"], tau[:6], rtol=1e-12, atol=1e-10)
        assert signals["reward_ctrl"] == pytest.approx(signals_b["reward_ctrl"], rel=1e-13)
        checked += 1
        touching += meas.contact_steps > 0
    assert checked >= 25 and touching >= 10
    assert not np.allclose(signals["tau_ext_nm"], 0.0) or meas.contact_steps == 0


def test_the_compiled_expert_pickles_with_its_memory() -> None:
    """A compiled controller copied mid-episode (pickle, deepcopy) carries its memory: the copy's next amplifier
    inputs equal the original's."""
    import copy
    import pickle

    env = gym.make("fpgym/PumaPolish-v0")
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=0)
    for _ in range(300):
        obs, *_ = env.step(expert(obs))
    ctrl = expert.controller
    twins = [pickle.loads(pickle.dumps(ctrl)), copy.deepcopy(ctrl)]
    args = (obs[0:6], obs[6:12], obs[12:18], obs[18:24], obs[24:30], obs[30:36], obs[36:42], 100.0)
    expected = ctrl(*args)
    for twin in twins:
        assert twin.compiled and np.array_equal(twin(*args), expected)
        assert twin.force_integral == ctrl.force_integral
