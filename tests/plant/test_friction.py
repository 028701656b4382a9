"""Friction fidelity: the tool–workpiece contact is Coulomb (carries ζ·F_n) from well below the slowest planned
sliding speed, on a sliding-block probe with each surface task's own contact, force and tool mass, and along the
expert's path; the earlier contact (``solreffriction`` 0.05 s, ``impratio`` 1) is shown failing both. The drives'
``drive_friction="smooth"`` option is the controller's own friction model in the plant."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from conftest import expert_after, load_script

from fpgym.controllers.torque_split import TorqueSplitConfig
from fpgym.eval.contact_grid import friction_along_path
from fpgym.plant.friction_probe import contact_of, coulomb_onset, effective_mass_kg, slide
from fpgym.plant.puma import SMOOTH_COULOMB_SPEED
from fpgym.plant.scene import ContactParams

SURFACE_IDS = ["fpgym/PumaPolish-v0", "fpgym/PumaDeburr-v0", "fpgym/Irb140Polish-v0", "fpgym/Irb140Deburr-v0"]
EARLIER = dict(solreffriction=(0.05, 1.0), impratio=1.0)


def _probe_conditions(env_id: str, **kwargs) -> tuple[ContactParams, dict, float]:
    """The id's compiled contact, the probe's force/mass/radius, and the slowest planned speed."""
    env = gym.make(env_id, **kwargs)
    base = env.unwrapped
    base.reset(seed=0)
    spec = base.task.spec
    mass = effective_mass_kg(base.model, base.data, base.plant.tcp_site, np.array([0.0, 1.0, 0.0]))  # along +y
    probe = dict(normal_force_n=spec.force_n, mass_kg=mass, radius_m=base.robot.tool_radius_m)
    return contact_of(base.model), probe, spec.slowest_planned_speed_mps


@pytest.mark.parametrize("env_id", SURFACE_IDS, ids=[e.split("/")[1] for e in SURFACE_IDS])
def test_probe_feels_coulomb_at_the_slowest_planned_speed_and_ten_times_it(env_id: str) -> None:
    contact, probe, slowest = _probe_conditions(env_id)
    assert 1e-3 < slowest < 0.02
    for speed in (slowest, 10 * slowest):
        result = slide(contact, speed, **probe)
        assert result.coulomb_fraction == pytest.approx(1.0, abs=0.05), (speed, result)
        assert result.normal_force_n == pytest.approx(probe["normal_force_n"], rel=1e-3)
        assert result.normal_jitter_n < 1e-3 * probe["normal_force_n"]  # a steady slide, no hopping
    assert coulomb_onset(contact, **probe) < slowest / 4  # well below: the friction is Coulomb before the plan needs it


def test_probe_sees_the_earlier_contact_creep() -> None:
    """The check can fail: with the earlier tangential settings the PUMA's tool carried a fraction of ζ·F_n."""
    contact, probe, slowest = _probe_conditions("fpgym/PumaPolish-v0", **EARLIER)
    assert contact.solreffriction == (0.05, 1.0) and contact.impratio == 1.0
    assert slide(contact, slowest, **probe).coulomb_fraction < 0.5
    assert coulomb_onset(contact, **probe) > 10 * slowest / 4


def test_probe_refuses_a_non_sliding_case() -> None:
    with pytest.raises(ValueError):
        slide(replace(contact_of(gym.make("fpgym/PumaPolish-v0").unwrapped.model), friction=0.0), 0.01)


def test_friction_along_the_experts_path() -> None:
    rows = friction_along_path("fpgym/PumaPolish-v0")
    moving = [r for r in rows if r["low_mps"] >= 1e-3]
    assert sum(r["periods"] for r in moving) > 5000
    assert all(r["within"] >= 0.95 for r in moving), rows
    earlier = friction_along_path("fpgym/PumaPolish-v0", **EARLIER)
    slow = [r for r in earlier if 1e-3 <= r["low_mps"] < 1e-2]
    assert slow and all(r["within"] < 0.5 for r in slow), earlier


# ---------------------------------------------------------------- drive friction
def test_smooth_drive_friction_is_the_controllers_model() -> None:
    env, expert, obs = expert_after("fpgym/PumaPolish-v0", 800, drive_friction="smooth")
    base = env.unwrapped
    plant = base.plant
    assert not base.model.dof_frictionloss.any()
    coulomb = np.array([d.joint_coulomb for d in base.robot.drives])
    assert np.allclose(plant.coulomb_nm, coulomb) and np.allclose(coulomb, 6.0)  # ri·Mdf = 100 · 0.06 N·m
    plant.substeps, substeps = 1, plant.substeps  # one physics step: the force it applied is of the speed before it
    qvel = base.data.qvel[:6].copy()
    plant.step_normalized(expert(obs))
    plant.substeps = substeps
    expected = -coulomb * np.tanh(qvel * plant.gear / SMOOTH_COULOMB_SPEED)
    assert np.allclose(base.data.qfrc_applied[:6], expected, rtol=1e-12, atol=1e-12)
    assert np.abs(expected).max() > 1.0  # the joints move: the check sees a force
    assert SMOOTH_COULOMB_SPEED == TorqueSplitConfig().coulomb_speed  # the plant's ω₀ is the controller's


def test_smooth_drive_friction_is_randomised_and_refused_where_the_step_cannot_resolve_it() -> None:
    env = gym.make("fpgym/PumaPolish-v0", drive_friction="smooth", randomize="train")
    _, info = env.reset(seed=3)
    scale = info["randomization"]["coulomb_scale"]
    assert scale != 1.0 and np.allclose(env.unwrapped.plant.coulomb_nm, 6.0 * scale)
    with pytest.raises(ValueError, match="drive_friction='smooth' needs timestep"):
        gym.make("fpgym/PumaInsert-v0", drive_friction="smooth")  # its 0.25 ms step
    gym.make("fpgym/PumaInsert-v0", drive_friction="smooth", timestep=1e-4).reset(seed=0)


def test_without_drive_friction_the_plant_has_none() -> None:
    env = gym.make("fpgym/PumaPolish-v0", drive_friction="none")
    env.reset(seed=0)
    assert not env.unwrapped.model.dof_frictionloss.any() and not env.unwrapped.plant.coulomb_nm.any()
    default = gym.make("fpgym/PumaPolish-v0").unwrapped
    assert np.allclose(default.model.dof_frictionloss, 6.0)


def test_surface_ids_have_coulomb_friction_and_insertion_the_documented_walls() -> None:
    for env_id in SURFACE_IDS:  # Coulomb from ≈ 1 mm/s: 10× slower tangential time constant, impratio 10
        model = gym.make(env_id).unwrapped.model
        assert tuple(model.pair_solreffriction[0]) == (0.02, 1.0) and model.opt.impratio == 10.0
    walls = []
    for env_id in ("fpgym/PumaInsert-v0", "fpgym/Irb140Insert-v0"):  # the same, earlier, creeping walls on both
        model = gym.make(env_id).unwrapped.model
        assert (model.pair_solreffriction == (0.05, 1.0)).all() and model.opt.impratio == 1.0
        walls.append((model.pair_solreffriction.tolist(), model.opt.impratio))
    assert walls[0][1] == walls[1][1]


@pytest.mark.slow
def test_friction_probe_script(tmp_path, capsys) -> None:
    pytest.importorskip("matplotlib")
    module = load_script("baselines/friction_probe.py")
    assert module.main(["--png", str(tmp_path / "probe.png")]) == 0
    out = capsys.readouterr().out
    assert "| default | PUMA (6 kg, 100 N, ζ 0.12) |" in out and "Coulomb from [mm/s]" in out
    assert "| 30–100 | " in out and (tmp_path / "probe.png").stat().st_size > 10_000
    assert "| difference RMS [N·m] |" in out


def test_drive_friction_mismatch_is_seen_and_vanishes_on_the_smooth_plant() -> None:
    """The plant's friction loss differs from the controller's model by N·m on the slow joints; with
    ``drive_friction="smooth"`` the plant applies the model itself (of the measured, not the desired, speed)."""
    from fpgym.eval.contact_grid import drive_friction_mismatch

    m = drive_friction_mismatch("fpgym/PumaPolish-v0")
    assert (m["rms_nm"][[1, 2, 4]] > 0.5).all() and m["slow_share"][1] > 0.2, m
    smooth = drive_friction_mismatch("fpgym/PumaPolish-v0", drive_friction="smooth")
    slow = [1, 2, 4]  # joints 2, 3, 5: measured 0.80 → 0.006, 1.07 → 0.022, 1.37 → 0.012 N·m RMS
    assert (smooth["rms_nm"][slow] < 0.05 * m["rms_nm"][slow]).all(), smooth
