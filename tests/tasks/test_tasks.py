"""Paths, timing law and the IK reference of the polishing task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import per_id

from fpgym.env import make_task
from fpgym.interfaces.reference import TOOL_DOWN, build_reference
from fpgym.robots.pinocchio_model import TOOL_FRAME, build_pinocchio
from fpgym.robots.puma import make_robot
from fpgym.tasks.base import flat_wrench
from fpgym.tasks.paths import CirclePath, LinePath, out_and_back, quintic

DT = 5e-4


def test_quintic_is_rest_to_rest() -> None:
    assert quintic(0.0) == (0.0, 0.0, 0.0) and quintic(1.0) == (1.0, 0.0, 0.0)
    s, ds, dds = quintic(0.5)
    assert s == pytest.approx(0.5) and ds == pytest.approx(1.875) and dds == pytest.approx(0.0)
    eps = 1e-6
    for tau in (0.1, 0.37, 0.8):
        assert quintic(tau)[1] == pytest.approx((quintic(tau + eps)[0] - quintic(tau - eps)[0]) / (2 * eps), rel=1e-6)
        assert quintic(tau)[2] == pytest.approx((quintic(tau + eps)[1] - quintic(tau - eps)[1]) / (2 * eps), rel=1e-5)


def test_out_and_back_returns_to_start() -> None:
    assert out_and_back(0.2, 0.5, 3.0) == (0.0, 0.0, 0.0, 0)
    assert out_and_back(3.5, 0.5, 3.0)[0] == pytest.approx(1.0)
    assert out_and_back(6.5, 0.5, 3.0)[0] == pytest.approx(0.0)
    assert out_and_back(2.0, 0.5, 3.0)[3] == 1 and out_and_back(5.0, 0.5, 3.0)[3] == 2


@pytest.mark.parametrize("path", [LinePath((0, 0, 0), (0.2, 0.1, 0)), CirclePath((0.5, 0, 0.3), 0.08)])
def test_path_derivatives(path) -> None:
    eps = 1e-6
    for s in (0.1, 0.5, 0.9):
        p, dp, ddp = path(s)
        assert np.allclose(dp, (path(s + eps)[0] - path(s - eps)[0]) / (2 * eps), atol=1e-7)
        assert np.allclose(ddp, (path(s + eps)[1] - path(s - eps)[1]) / (2 * eps), atol=1e-5)


@pytest.mark.parametrize("robot", ["paper", "puma560"])
@pytest.mark.parametrize("path", ["line", "circle"])
def test_reference_is_consistent(robot: str, path: str) -> None:
    params = make_robot(robot)
    task = make_task("puma", "polish", path=path).spec
    ref = build_reference(task, params, DT)
    assert ref.steps == int(round(task.total_s / DT))
    model = build_pinocchio(params)
    data = model.createData()
    fid = model.getFrameId(TOOL_FRAME)
    for k in range(0, ref.steps + 1, 997):
        pin.framesForwardKinematics(model, data, ref.q[k])
        assert np.allclose(data.oMf[fid].translation, ref.p[k], atol=1e-9)
        assert np.allclose(data.oMf[fid].rotation, TOOL_DOWN, atol=1e-9)
        jac = pin.computeFrameJacobian(model, data, ref.q[k], fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.allclose(ref.tau_ext[k], jac[:3].T @ ref.wrench[k], atol=1e-9)
    fd_qd = np.gradient(ref.q, ref.t, axis=0)
    fd_qdd = np.gradient(ref.qd, ref.t, axis=0)
    assert np.abs(fd_qd - ref.qd)[1:-1].max() < 1e-5
    assert np.abs(fd_qdd - ref.qdd)[1:-1].max() < 1e-3 * max(1.0, np.abs(ref.qdd).max())
    # back at the start at the end; force ramps in from 0 to the target
    assert np.allclose(ref.p[-1], ref.p[0], atol=1e-12)
    assert ref.force_n[0] == 0.0 and ref.force_n[-1] == task.force_n


def test_desired_wrench_is_tilted_by_the_friction_angle() -> None:
    w = flat_wrench(100.0, 0.12, np.array([0.0, 0.1, 0.0]), 1e-3)
    assert np.linalg.norm(w) == pytest.approx(100.0 * np.sqrt(1 + 0.12**2), rel=1e-4)  # 100.72 N [FZ eq. 24]
    assert w[1] > 0 and w[2] == -100.0  # along the motion (tool drags the surface), into the surface
    back = flat_wrench(100.0, 0.12, np.array([0.0, -0.1, 0.0]), 1e-3)
    assert back[1] == pytest.approx(-w[1])  # atan2, not atan: the tangential part flips on the way back


def test_position_only_mode_has_zero_desired_force() -> None:
    ref = build_reference(make_task("puma", "polish", contact=False, duration_s=1.0).spec, make_robot("paper"), DT)
    assert not ref.force_n.any() and not ref.tau_ext.any()


def test_a_spec_refuses_an_unknown_path() -> None:
    with pytest.raises(ValueError, match="path"):
        make_task("puma", "polish", path="spiral")
    with pytest.raises(ValueError, match="path"):  # an event-driven polishing task runs along a line
        make_task("irb140", "polish", path="circle")


@pytest.mark.parametrize("env_id", per_id())
def test_every_task_builds_its_step_info_with_the_one_builder(env_id: str) -> None:
    """Every task's per-step info starts with the same keys, in the same order (fpgym.tasks.base.step_info), at the
    reset's step and after one; a task's own keys come after them."""
    import gymnasium as gym

    from fpgym.tasks.base import STEP_INFO_KEYS

    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    task_keys = [k for k in env.unwrapped.task.update(0, env.unwrapped.interface.measure())]
    assert task_keys[: len(STEP_INFO_KEYS)] == list(STEP_INFO_KEYS)
    _, _, _, _, info = env.step(env.action_space.sample() * 0)
    assert all(k in info for k in STEP_INFO_KEYS)
    env.close()
