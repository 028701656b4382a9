"""A MuJoCo ``<dcmotor>`` drive built by fpgym against the paper's motor equations (10) [FZ]:

L dI/dt + R I + kc ω = ku Ũ,   km I = J ω' + kv ω + Mdf sign(ω) + n*,   α' = ω / ri   (motor side)
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fpgym.robots.mjcf import robot_actuators, robot_bodies
from fpgym.robots.model import Inertial, Joint, Pose, RobotParams
from fpgym.robots.puma import PAPER_DRIVE

DRIVE = PAPER_DRIVE


def _one_joint(drive=DRIVE, link_izz: float = 0.5, timestep: float = 1e-5) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A vertical-axis joint (no gravity torque) carrying a link of inertia ``link_izz`` [kg·m²]."""
    link = Inertial(1.0, np.zeros(3), np.diag([link_izz / 2, link_izz / 2, link_izz]))
    joint = Joint("joint1", Pose(), link, (-1e3, 1e3), np.zeros(3))
    tiny = Inertial(1e-6, np.zeros(3), np.eye(3) * 1e-9)
    robot = RobotParams("one", (joint,), (drive,), Pose(), Pose(), 0.01, tiny, (), (0.0,))
    xml = f"""<mujoco><option timestep="{timestep}" integrator="implicitfast"/>
      <default><default class="visual"><geom contype="0" conaffinity="0"/></default></default>
      <worldbody>{robot_bodies(robot)}</worldbody><actuator>{robot_actuators(robot)}</actuator></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def _run(model, data, volts: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    data.ctrl[0] = volts
    n = int(round(t_end / model.opt.timestep))
    out = np.zeros((n, 4))
    for k in range(n):
        mujoco.mj_step(model, data)
        out[k] = data.time, data.act[0], data.qvel[0] * DRIVE.gear, data.qpos[0]
    return out[:, 0], out[:, 1:]


def test_electrical_time_constant_and_stall_torque() -> None:
    model, data = _one_joint(link_izz=1e9)  # rotor effectively locked
    tau_e = DRIVE.inductance / DRIVE.resistance
    assert model.actuator_dynprm[0, 0] == pytest.approx(tau_e)
    volts = 10.0
    t, x = _run(model, data, volts, 10 * tau_e)
    i_at_tau = np.interp(tau_e, t, x[:, 0])
    assert i_at_tau == pytest.approx((1 - np.exp(-1)) * volts / DRIVE.resistance, rel=2e-3)
    stall_joint_torque = DRIVE.gear * DRIVE.torque_const * volts / DRIVE.resistance  # ri km V / R [N·m]
    assert data.qfrc_actuator[0] == pytest.approx(stall_joint_torque * (1 - np.exp(-10)), rel=1e-3)


def test_no_load_speed_with_viscous_and_coulomb_friction() -> None:
    model, data = _one_joint(link_izz=1e-3, timestep=1e-4)
    volts = 10.0
    _run(model, data, volts, 3.0)
    d = DRIVE
    # steady state of (10): km I = kv ω + Mdf and V = R I + kc ω
    omega = (d.torque_const * volts / d.resistance - d.coulomb) / (
        d.viscous + d.torque_const * d.back_emf_const / d.resistance
    )
    assert data.qvel[0] * d.gear == pytest.approx(omega, rel=2e-3)


def test_voltage_step_matches_independent_integration_of_eq10() -> None:
    drive = replace(DRIVE, coulomb=0.0)  # the discontinuous sign(ω) term is checked separately above
    link_izz = 0.5
    model, data = _one_joint(drive, link_izz=link_izz)
    volts, t_end = 10.0, 0.3
    t, x = _run(model, data, volts, t_end)
    d = drive
    j_total = d.rotor_inertia + link_izz / d.gear**2  # link inertia reflected to the motor shaft

    def rhs(_t, s):
        i, w, _a = s
        return [
            (volts - d.resistance * i - d.back_emf_const * w) / d.inductance,
            (d.torque_const * i - d.viscous * w) / j_total,
            w / d.gear,
        ]

    ref = solve_ivp(rhs, (0, t[-1]), [0, 0, 0], t_eval=t, rtol=1e-10, atol=1e-12, method="LSODA").y.T
    for col, name in enumerate(["current", "motor speed", "angle"]):
        err = np.abs(x[:, col] - ref[:, col]).max() / np.abs(ref[:, col]).max()
        assert err < 5e-4, f"{name}: relative error {err:.2e}"
