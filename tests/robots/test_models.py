"""The MuJoCo and Pinocchio models are built from one table and must describe the same robot."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from fpgym.plant.scene import compile_scene, robot_only_xml
from fpgym.robots.irb140 import irb140
from fpgym.robots.mjcf import TCP_SITE
from fpgym.robots.pinocchio_model import FLANGE_FRAME, TOOL_FRAME, build_pinocchio
from fpgym.robots.puma import ROBOTS, make_robot

ALL_ROBOTS = {**ROBOTS, "irb140": irb140}

RTOL = 1e-6


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(np.abs(b).max(), 1e-12)
    assert np.abs(a - b).max() <= RTOL * scale, f"max diff {np.abs(a - b).max():.3e} vs scale {scale:.3e}"


@pytest.mark.parametrize("robot", sorted(ALL_ROBOTS))
def test_mujoco_matches_pinocchio(robot: str) -> None:
    params = ALL_ROBOTS[robot]()
    m = compile_scene(robot_only_xml(params))
    d = mujoco.MjData(m)
    tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
    pmodel = build_pinocchio(params)
    pdata = pmodel.createData()
    fid = pmodel.getFrameId(TOOL_FRAME)
    rng = np.random.default_rng(1)
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mass = np.zeros((m.nv, m.nv))
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, 6)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        pin.framesForwardKinematics(pmodel, pdata, q)
        _close(d.site_xpos[tcp_site], pdata.oMf[fid].translation)
        _close(d.site_xmat[tcp_site].reshape(3, 3), pdata.oMf[fid].rotation)
        mujoco.mj_jacSite(m, d, jacp, jacr, tcp_site)
        jac = pin.computeFrameJacobian(pmodel, pdata, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        _close(np.vstack([jacp, jacr]), jac)
        mujoco.mj_fullM(m, d, mass)
        upper = pin.crba(pmodel, pdata, q)  # includes the reflected rotor inertia ri² J on the diagonal
        _close(mass, np.triu(upper) + np.triu(upper, 1).T)
        _close(d.qfrc_bias, pin.computeGeneralizedGravity(pmodel, pdata, q))


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_reflected_rotor_inertia_is_in_both_mass_matrices(robot: str) -> None:
    params = make_robot(robot)
    pmodel = build_pinocchio(params)
    assert np.allclose(pmodel.armature, [d.gear**2 * d.rotor_inertia for d in params.drives])
    model = compile_scene(robot_only_xml(params))
    assert np.allclose(model.actuator_armature, [d.rotor_inertia for d in params.drives])
    assert np.allclose(model.actuator_gear[:, 0], [d.gear for d in params.drives])


def _standard_dh(q: np.ndarray, d: list[float], a: list[float], alpha: list[float]) -> np.ndarray:
    """Forward kinematics of a standard-DH table (the last frame in the base), written out independently."""
    pose = np.eye(4)
    for qi, di, ai, al in zip(q, d, a, alpha):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(al), np.sin(al)
        pose = pose @ np.array(
            [
                [ct, -st * ca, st * sa, ai * ct],
                [st, ct * ca, -ct * sa, ai * st],
                [0.0, sa, ca, di],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return pose


def test_puma560_kinematics_are_corkes() -> None:
    """``robot="puma560"`` against Corke's Robotics Toolbox ``Puma560`` (its standard-DH table, d1 = 26.45 in):
    the flange (DH frame 6) agrees to 1e-6 m in Pinocchio and in MuJoCo over random poses."""
    inch = 0.0254
    rtb = dict(
        d=[26.45 * inch, 0.0, 0.15005, 0.4318, 0.0, 0.0],
        a=[0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0],
        alpha=[np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0],
    )
    params = make_robot("puma560")
    pmodel = build_pinocchio(params)
    pdata = pmodel.createData()
    model = compile_scene(robot_only_xml(params))
    data = mujoco.MjData(model)
    tool = model.body("tool").id
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        expected = _standard_dh(q, **rtb)
        pin.framesForwardKinematics(pmodel, pdata, q)
        flange = pdata.oMf[pmodel.getFrameId(FLANGE_FRAME)]
        assert np.abs(flange.translation - expected[:3, 3]).max() < 1e-6
        assert np.abs(flange.rotation - expected[:3, :3]).max() < 1e-9
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        assert np.abs(data.xpos[tool] - expected[:3, 3]).max() < 1e-6  # the tool body sits on the flange
    # (fpgym's earlier d1 = 0.672 m, the rounded value, put the flange 0.17 mm off: this test fails with it)


def test_irb140_zero_pose_is_abbs() -> None:
    """At q = 0 (ABB's calibration pose) the flange is at (515, 0, 712) mm, its z axis along +x."""
    params = irb140()
    model = build_pinocchio(params)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(6))
    flange = data.oMf[model.getFrameId(FLANGE_FRAME)]
    assert np.allclose(flange.translation, [0.515, 0.0, 0.712], atol=1e-12)
    assert np.allclose(flange.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    assert sum(j.link.mass for j in params.joints) + params.tool_mass.mass + 35.0 == pytest.approx(98.0, abs=1.0)


@pytest.mark.parametrize("robot", sorted(ALL_ROBOTS))
def test_link_inertias_are_physical(robot: str) -> None:
    params = ALL_ROBOTS[robot]()
    for joint in params.joints:
        assert joint.link.is_physical(), joint.name
    assert params.tool_mass.is_physical()


def test_puma560_published_inconsistencies_are_fixed() -> None:
    """Corke's link 1 (m = 0, one principal moment) and link 3 (triangle inequality) as fixed in puma.py."""
    params = make_robot("puma560")
    link1, link3 = params.joints[0].link, params.joints[2].link
    assert link1.mass > 0 and np.allclose(sorted(link1.principal_moments()), [0.175, 0.175, 0.35])
    a, b, c = link3.principal_moments()
    assert np.isclose(a + b, c)  # on the boundary: Iyy := Ixx + Izz
    assert np.isclose(sum(link3.principal_moments()), 0.066 + 0.0785 + 0.0125)


def test_unknown_robot_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown robot"):
        make_robot("kuka")
