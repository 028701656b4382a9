"""Plant realism: the sliding contact is steady and never flickers (no single physics-step drops under load)
with fpgym's contact settings; it hops with MuJoCo's defaults and with a hard impedance, and flickered with the
earlier impedance (dmin 0.7) — which is why they are not used; the scored force is the mean over a control
period's physics steps, read from MuJoCo's sensor history; position-only mode has no contact."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import expert_after

from fpgym.eval.contact_grid import drop_runs, episode_contact, grid
from fpgym.experts import ImpedancePolicy

MUJOCO_DEFAULT_CONTACT = dict(solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001), solreffriction=(0.02, 1.0))
EARLIER_IMPEDANCE = dict(solimp=(0.7, 0.95, 0.001))


def _drag(**kwargs) -> tuple[np.ndarray, np.ndarray]:
    """Presses with the desired force and drags the tool out and back with the impedance baseline; returns the
    normal force at every physics step and whether the tool was moving along the path."""
    env = gym.make("fpgym/PumaPolish-v0", **kwargs)
    base = env.unwrapped
    policy = ImpedancePolicy(env)
    obs, _ = env.reset(seed=0)
    force, moving = [], []
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        _, samples = base.plant.period_force_samples()
        force.append(-samples[:, 2])
        moving.append(np.full(len(samples), info["phase"] != "ramp"))
        if terminated or truncated:
            assert not truncated, info.get("diverged_reason")
            return np.concatenate(force), np.concatenate(moving)


@pytest.mark.parametrize(
    "kwargs",
    [dict(), dict(path="circle", force_n=50.0), dict(arm="puma560")],
    ids=["line-100N", "circle-50N", "puma560"],
)
def test_contact_steady_under_drag(kwargs: dict) -> None:
    force, moving = _drag(**kwargs)
    target = kwargs.get("force_n", 100.0)
    f = force[moving]
    assert (f > 0).all(), "contact lost while sliding"
    assert f.min() > 0.7 * target and f.max() < 1.3 * target, (f.min(), f.max())
    jitter = np.diff(f[::10]).std()  # control-period-to-period chatter [N]; a hopping contact gives tens of N
    assert jitter < 0.5, jitter


@pytest.mark.parametrize("contact", [MUJOCO_DEFAULT_CONTACT, dict(solimp=(0.95, 0.99, 0.001))], ids=["default", "hard"])
def test_other_contact_settings_hop_on_the_circle(contact: dict) -> None:
    """Why the defaults are what they are: MuJoCo's default contact, and a harder impedance, lose contact."""
    force, moving = _drag(path="circle", force_n=50.0, **contact)
    f = force[moving]
    assert (f == 0).any() and np.diff(f).std() > 1.0


def test_mujoco_default_contact_hops() -> None:
    force, moving = _drag(**MUJOCO_DEFAULT_CONTACT)
    f = force[moving]
    assert (f == 0).any() and np.diff(f).std() > 1.0


def test_drop_runs() -> None:
    assert drop_runs(np.array([0, 1, 1, 0, 1, 0, 0, 0, 1, 0], dtype=bool)) == [1, 3]  # edges are not drops


@pytest.mark.slow
def test_no_single_step_drops_on_a_grid() -> None:
    """The issue's grid, coarse (the full one: ``python baselines/contact_grid.py``): the expert on lines and
    circles, 30 and 150 N, ζ 0.05 and 0.3, 2 and 6 s — never a contact drop of one or two physics steps."""
    rows = list(grid(["line", "circle"], [30.0, 150.0], [0.05, 0.3], [2.0, 6.0]))
    assert all(r["steps"] > 0 and not r["diverged"] for r in rows)
    assert sum(r["flicker"] for r in rows) == 0, [r for r in rows if r["flicker"]]


def test_the_grid_sees_flicker_with_the_earlier_impedance() -> None:
    """The check can fail: with dmin 0.7 the contact switched the load on and off between single physics steps
    (line, 30 N, 2 s: the case that showed it)."""
    row = episode_contact(path="line", force_n=30.0, duration_s=2.0, **EARLIER_IMPEDANCE)
    assert row["flicker"] > 10


def test_scored_force_is_the_mean_over_the_period() -> None:
    """``info["force_n"]`` is the mean of the contact force over the period's physics steps, as a per-step loop
    of MuJoCo's instantaneous sensor gives it (the history's layout is MuJoCo's)."""
    env, expert, obs = expert_after("fpgym/PumaPolish-v0", 900, path="circle")
    base = env.unwrapped
    plant, action = base.plant, expert(obs)
    state = np.empty(mujoco.mj_stateSize(base.model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(base.model, base.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    adr = base.model.sensor_adr[base.model.sensor("tool_contact").id]
    manual = []
    np.multiply(action, plant.voltage_max, out=base.data.ctrl)
    for _ in range(plant.substeps):
        mujoco.mj_step(base.model, base.data)
        manual.append(-base.data.sensordata[adr + 2])
    mujoco.mj_setState(base.model, base.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    obs, _, _, _, info = env.step(action)
    assert info["force_n"] == pytest.approx(np.mean(manual), abs=1e-9)
    assert np.ptp(manual) > 1e-6  # the samples differ: the mean is not the last sample


def test_position_only_mode_has_no_contact() -> None:
    force, _ = _drag(contact=False, duration_s=1.0, ramp_s=0.1)
    assert (force == 0).all()
