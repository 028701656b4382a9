"""The ``observer`` baseline: the PUMA's friction calibration run, the generalized-momentum observer, the
``force_feedback="observer"`` option of the torque-split expert and the policy it makes (docs/observer.md)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest
from conftest import load_script

import fpgym
from fpgym.controllers.momentum_observer import (
    FrictionFit,
    MomentumObserver,
    fit_friction,
    moving_weights,
    normal_force,
)
from fpgym.experts.calibration import calibrate_episode, identify, plant_friction
from fpgym.experts.observer import OBSERVER_FORCE_LOOP, ObserverForce
from fpgym.policies.tracks import track
from fpgym.robots.pinocchio_model import build_pinocchio
from fpgym.robots.puma import make_robot
from fpgym.wrappers.scorecard import Scorecard

SEED = 7
"""An episode seed outside the protocol's evaluation, validation and tuning seeds."""


def _errors(env: gym.Env, coulomb: np.ndarray, viscous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, v = plant_friction(env)
    return np.abs(coulomb / c - 1.0), np.abs(viscous / v - 1.0)


def test_the_calibration_identifies_the_nominal_plants_friction_within_20_percent_without_touching() -> None:
    env = gym.make("fpgym/PumaPolish-v1")
    obs, _ = env.reset(seed=SEED)
    fit, rec = identify(env, obs)
    coulomb, viscous = _errors(env, fit.coulomb_nm, fit.viscous_nms)
    assert coulomb.max() < 0.2 and viscous.max() < 0.2, (fit, plant_friction(env))
    assert rec.touching_steps == 0  # free space: the tool was lifted clear of the workpiece
    assert abs(fit.mass_scale - 1.0) < 0.05
    assert np.all(np.abs(rec.qd[rec.steady]) > 0.05)  # the fit's samples are all on the constant-speed sweeps


def test_the_calibration_identifies_a_drawn_plant_where_the_nominal_friction_is_off_by_more_than_20_percent() -> None:
    """On a drawn ``ood-far`` plant (Coulomb friction × 1.63, masses × 1.29): the identified Coulomb and viscous
    friction are within 20 % of the plant's, the nominal Coulomb friction is not (the test that must fail without
    the calibration), and the mass scale is found. The calibration runs on a copy: the env stays at step 0."""
    env = gym.make("fpgym/PumaInsert-v1", randomize="ood-far")
    obs, info = env.reset(seed=50_000)
    draws = info["randomization"]
    assert abs(draws["coulomb_scale"] - 1.0) > 0.4
    fit = calibrate_episode(env, obs)
    assert env.unwrapped.step_index == 0
    coulomb, viscous = _errors(env, fit.coulomb_nm, fit.viscous_nms)
    assert coulomb.max() < 0.2 and viscous.max() < 0.2
    nominal = np.array([d.joint_coulomb for d in env.unwrapped.robot.drives])
    assert _errors(env, nominal, fit.viscous_nms)[0].min() > 0.2
    assert fit.mass_scale == pytest.approx(draws["mass_scale"], rel=0.05)


def test_the_friction_fit_recovers_known_coefficients_and_refuses_a_joint_moving_one_way() -> None:
    model = build_pinocchio(make_robot("paper"))
    data = model.createData()
    rng = np.random.default_rng(0)
    n = model.nv
    q = rng.uniform(-0.5, 0.5, (400, n))
    qd = rng.choice([-1.0, 1.0], (400, n)) * rng.uniform(0.05, 0.3, (400, n))
    qdd = np.zeros((400, n))
    coulomb, viscous = rng.uniform(3, 9, n), rng.uniform(20, 60, n)
    tau = np.array([1.1 * (pin.rnea(model, data, q[i], qd[i], qdd[i])) for i in range(400)])  # heavier links
    tau += coulomb * np.sign(qd) + viscous * qd
    fit = fit_friction(model, q, qd, qdd, tau)
    assert fit.coulomb_nm == pytest.approx(coulomb, rel=1e-6)
    assert fit.viscous_nms == pytest.approx(viscous, rel=1e-6)
    assert fit.mass_scale == pytest.approx(1.1, rel=1e-6)
    with pytest.raises(ValueError, match="joint 3 does not move both ways"):
        qd[:, 2] = np.abs(qd[:, 2])
        fit_friction(model, q, qd, qdd, tau)


def _simulate(tau_ext: np.ndarray, friction: FrictionFit, model_friction: FrictionFit | None) -> np.ndarray:
    """The nominal arm driven off its gravity-holding torque against ``friction``, with ``tau_ext`` from 0.1 s on
    (Pinocchio's forward dynamics, semi-implicit Euler at 10 × the 1 kHz sampling rate, 0.6 s); the estimate of
    an observer with ``model_friction`` at the end [N·m]."""
    robot = make_robot("paper")
    model = build_pinocchio(robot)
    data = model.createData()
    q, qd = np.array(robot.ik_seed, dtype=float), np.zeros(model.nv)
    tau_m = pin.computeGeneralizedGravity(model, data, q) + 30.0 * np.cos(np.arange(model.nv))  # some motion
    observer = MomentumObserver(model, 1e-3, 40.0, model_friction, smooth_speed=1e-2)
    for k in range(600):
        observer.update(q, qd, tau_m)
        for _ in range(10):
            tau = tau_m - friction.torque(qd, smooth_speed=1e-2) + (tau_ext if k >= 100 else 0.0)
            qd = qd + 1e-4 * pin.aba(model, data, q, qd, tau)
            q = q + 1e-4 * qd
    assert np.sum(np.abs(qd) > 0.1) >= 3  # in motion against the friction
    return observer.update(q, qd, tau_m).copy()


def test_the_momentum_observer_recovers_a_known_external_torque() -> None:
    """On a simulated arm in motion with friction, a step of external torque at 0.1 s: after 0.5 s (20 time constants
    of K_O = 40 /s) the estimate is within 2 % of it (the zero estimate is off by all of it); in free motion it is
    ≈ 0; an observer without the friction model is off by the friction of the moving joints (Fc + Fv·q̇)."""
    n = 6
    friction = FrictionFit(np.full(n, 6.0), np.full(n, 50.0), 1.0, np.zeros(n), 0)
    tau_ext = np.array([5.0, -20.0, 12.0, 1.0, -2.0, 0.5])
    r = _simulate(tau_ext, friction, friction)
    assert np.linalg.norm(r - tau_ext) < 0.02 * np.linalg.norm(tau_ext)
    assert np.linalg.norm(_simulate(np.zeros(n), friction, friction)) < 0.05  # free motion: r ≈ 0
    blind = _simulate(tau_ext, friction, None)
    assert np.linalg.norm(blind - tau_ext) > 10.0 * np.linalg.norm(r - tau_ext) + 5.0


def test_the_normal_force_is_the_least_squares_size_along_the_tool_force() -> None:
    rng = np.random.default_rng(1)
    jac = rng.normal(size=(3, 6))
    unit = np.array([0.1, 0.0, -1.0])
    g = unit @ jac
    assert normal_force(-42.0 * g, jac, unit) == pytest.approx(42.0)
    w = moving_weights(np.array([0.0, 1.0, 0.001, -1.0, 0.0, 0.0]), 0.01)
    assert w[1] == pytest.approx(1.0) and w[0] == pytest.approx(1e-3) and 0.0 < w[2] < 0.02
    bad = -42.0 * g + np.array([100.0, 0, 0, 0, 0, 0]) * (w < 0.5)  # a large error on the joints at rest
    assert normal_force(bad, jac, unit, w) == pytest.approx(42.0, rel=0.05)
    assert moving_weights(np.zeros(3), 0.0) == pytest.approx(np.ones(3))


def test_the_observer_options_reach_the_observer_and_the_force_loop() -> None:
    env = gym.make("fpgym/PumaPolish-v1")
    policy = fpgym.make_expert(
        env,
        force_feedback="observer",
        observer_gain=120.0,
        observer_coulomb_speed=0.01,
        observer_friction_sign="desired",
        observer_stick_speed=0.004,
        force_ki=77.0,
    )
    ob = policy._observer
    assert isinstance(ob, ObserverForce) and policy.force_feedback == "observer"
    assert (ob.gain, ob.coulomb_speed, ob.desired_sign, ob.stick_speed) == (120.0, 0.01, True, 0.004)
    assert policy.config.force_ki == 77.0
    default = fpgym.make_expert(env, force_feedback="observer")
    assert default._observer.gain == OBSERVER_FORCE_LOOP["observer_gain"]
    assert default.config.force_ki == OBSERVER_FORCE_LOOP["force_ki"]
    obs, _ = env.reset(seed=SEED)
    diffs = []
    for _ in range(400):
        a, b = policy(obs), default(obs)
        diffs.append(float(np.max(np.abs(a - b))))
        obs, *_ = env.step(a)
    assert ob.observer.gain[0] == 120.0 and ob.fit is not None and ob.fit.samples > 0
    assert policy.signals()[0] == pytest.approx(ob.force_n)  # the force loop ran on the observer's force
    assert max(diffs) > 1e-6
    with pytest.raises(ValueError, match="observer_friction_sign"):
        fpgym.make_expert(env, force_feedback="observer", observer_friction_sign="sideways")
    with pytest.raises(ValueError, match="variant 'ours'"):
        fpgym.make_expert(env, "lq", force_feedback="observer")
    with pytest.raises(ValueError, match="must be > 0"):
        fpgym.make_expert(env, force_feedback="observer", observer_gain=0.0)


@pytest.mark.slow  # ≈ 5 s: two calibration runs and 1.5 s of contact
def test_on_the_plant_the_calibrated_observer_tracks_the_normal_force_and_the_nominal_friction_does_not() -> None:
    """On a drawn ``train`` plant in sliding contact (PumaPolish-v1, Coulomb friction × 1.35), the calibrated
    observer's normal force is within a few newtons of the plant's (RMS over 0.8–1.5 s) — the zero estimate is off by
    the whole ≈ 100 N — and better than the same observer on the nominal friction and masses (measured: 1.0 N
    against 3.6 N and 102 N)."""
    env = gym.make("fpgym/PumaPolish-v1", randomize="train")
    policy = fpgym.make_expert(env, force_feedback="observer")
    obs, info = env.reset(seed=50_000)
    assert abs(info["randomization"]["coulomb_scale"] - 1.0) > 0.3
    nominal = ObserverForce(env.unwrapped, env.unwrapped.robot, calibrate=False, **_observer_options())
    nominal.start(obs)
    errors, blind, forces = [], [], []
    for k in range(1500):
        action = policy(obs)  # its observer's update on this observation
        blind.append(nominal(obs, policy._units[k]))
        errors.append(policy._observer.force_n)
        obs, _, _, _, info = env.step(action)
        forces.append(info["force_n"])  # the period's true normal force (one step after the estimates' samples)
    rms = lambda e: float(np.sqrt(np.mean(np.square(np.subtract(e, forces)[800:]))))  # noqa: E731
    assert np.mean(forces[800:]) > 80.0
    assert rms(errors) < 3.0, rms(errors)
    assert rms(blind) > 2.0 * rms(errors), (rms(blind), rms(errors))


def _observer_options() -> dict:
    return {k: v for k, v in OBSERVER_FORCE_LOOP.items() if k.startswith("observer_")}


def test_the_observer_is_a_sensorless_baseline_of_both_puma_tracks() -> None:
    assert "observer" in track("puma-sensorless").baselines and "observer" in track("puma-wrist").baselines
    assert "observer" in fpgym.policies.registry.CLASSICAL


def _episode(env_id: str, level: str, seed: int, **options: object) -> dict:
    env = Scorecard(gym.make(env_id, randomize=level))
    policy = fpgym.make_expert(env, **options)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            return info["scorecard"]


@pytest.mark.slow  # two whole PumaPolish-v1 episodes and a calibration run
def test_the_observer_beats_the_paper_expert_on_a_train_episode_and_zero_fails() -> None:
    observer = _episode("fpgym/PumaPolish-v1", "train", SEED, force_feedback="observer")
    expert = _episode("fpgym/PumaPolish-v1", "train", SEED)
    assert observer["success"] and observer["force_err_rms_n"] < expert["force_err_rms_n"], (observer, expert)
    env = Scorecard(gym.make("fpgym/PumaPolish-v1", randomize="train"))
    env.reset(seed=SEED)
    while True:
        *_, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
        if terminated or truncated:
            break
    assert not info["scorecard"]["success"]


@pytest.mark.slow  # ≈ 40 PUMA episodes
def test_the_observer_tuning_script_prints_the_identification_the_gains_and_the_validation(
    capsys: pytest.CaptureFixture,
) -> None:
    module = load_script("baselines/tune_observer.py")
    assert module.main(["--quick", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "friction identification" in out and "largest relative error" in out
    assert "best: {'force_ki':" in out and "| train | observer |" in out and "| train | expert |" in out


def test_the_privileged_observer_runs_on_the_episode_s_true_friction_and_masses() -> None:
    """``privileged-observer`` (a reference of the PUMA tracks) skips the calibration and takes the episode's drawn
    Coulomb scale and mass scale; the calibrated observer identifies nearly the same (within 1 %), and the nominal
    fit is off by the draw (the test can fail)."""
    from fpgym.policies.registry import make_policy

    env = gym.make("fpgym/PumaPolish-v1", randomize="ood-far")
    obs, _ = env.reset(seed=50_001)
    draws = env.unwrapped.randomization
    privileged, calibrated = make_policy("privileged-observer", env, 0), make_policy("observer", env, 0)
    privileged(obs)
    calibrated(obs)
    truth, fit = privileged._observer.fit, calibrated._observer.fit
    nominal = privileged._observer.nominal_fit()
    assert truth.mass_scale == pytest.approx(draws["mass_scale"]) and truth.samples == 0
    assert np.allclose(truth.coulomb_nm, nominal.coulomb_nm * draws["coulomb_scale"])
    assert np.allclose(fit.coulomb_nm, truth.coulomb_nm, rtol=0.01) and fit.mass_scale == pytest.approx(
        truth.mass_scale, rel=0.01
    )
    assert not np.allclose(nominal.coulomb_nm, truth.coulomb_nm, rtol=0.2)
    env.close()
