"""The curved polishing task (fpgym/tasks/curved.py) on both robots: registered, Gymnasium-conformant, deterministic,
picklable on a drawn radius; its geometry (the true cylinder seated on the tool at the path's start, the errors in
the true surface's frame); the generic hook that reshapes the workpiece (the bounds MuJoCo's compiler would
compute); every kwarg of the task has a probe (:data:`KWARG_PROBES`, which tests/env/test_kwargs.py runs on both ids
at every level, and :data:`KWARG_BUILT`, which tests/env/test_composition.py reads back; both find them here by the
module's name, as they would a new task's) and a bad value is a ``ValueError`` naming it; the experts succeed on every
level where they should and trivial policies never do.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from conftest import assert_clone_continues_identically, by_scheme, per_id, short_kwargs
from gymnasium.utils.env_checker import check_env

import fpgym
from fpgym.eval.runner import run_jobs
from fpgym.tasks import TASKS
from fpgym.tasks.base import Measurement
from fpgym.tasks.curved import CurvedTask, seated

CURVED_IDS = ("fpgym/PumaCurved-v0", "fpgym/Irb140Curved-v0")
LEVELS = ("none", "train", "test")
Probe = Callable[[Any, Any], bool]  # (env.unwrapped, value) -> carries it?


def _geom(base: Any) -> int:
    return mujoco.mj_name2id(base.model, mujoco.mjtObj.mjOBJ_GEOM, "workpiece_top")


def _crown(base: Any) -> np.ndarray:
    """The true crown (the ``workpiece_top`` site), world [m]."""
    return base.plant.workpiece_frame()[0]


def _true_radius(base: Any) -> float:
    return float(base.model.geom_size[_geom(base), 0])


def _in_draw(base: Any, key: str, table: dict[str, Any], nominal: float | None) -> bool:
    """The episode's draw ``key`` lies in ``table``'s interval for the env's level (``nominal`` at ``"none"``)."""
    value = base.randomization[key]
    if base.randomize == "none":
        return value == nominal
    item = table[base.randomize]
    intervals = item if isinstance(item[0], (list, tuple)) else [item]
    return any(a <= value <= b for a, b in intervals)


def _start_tcp(base: Any) -> np.ndarray:
    """Where the robot's TCP starts (PUMA: on the path's start; IRB140: start_gap_m above it) [m]."""
    return base.plant.tcp_position().copy()


def _planned_start(spec: Any) -> np.ndarray:
    return spec.start_point if spec.timed else spec.tool_start


def _seated_crown(base: Any, surface_z_m: float) -> float:
    """The true crown's height for a planned crown ``surface_z_m``: raised by the seat and the drawn offset."""
    spec = base.task.spec
    rise, _ = seated(spec.radius_m, _true_radius(base), spec.tool_radius_m, spec.half_angle_rad)
    return surface_z_m + rise + base.randomization["surface_offset_m"]


def _reference_force(base: Any, v: float) -> bool:
    return not base.task.timed or base.interface.reference.force_n[-1] == pytest.approx(v)


def _radius_draw(b: Any) -> dict[str, Any]:
    """The true-radius draw in its spec file's form (per level one interval as a pair, several as a list)."""
    draw = b.task.spec.true_radius
    shown = {lv: [list(t) for t in v] for lv, v in draw.ood.items()}
    return {"train": list(draw.train), **{lv: v[0] if len(v) == 1 else v for lv, v in shown.items()}}


KWARG_BUILT: dict[str, Callable[[Any], Any]] = {
    "radius_m": lambda b: b.task.spec.radius_m,
    "true_radius_m": _radius_draw,
}
"""The task's own kwargs → what was built from them, in the spec file's units (tests/env/test_composition.py)."""
KWARG_PROBES: dict[str, tuple[Any, Probe]] = {
    "force_n": (2.0, lambda b, v: b.task.spec.force_n == v and b.task.force_n == v and _reference_force(b, v)),
    "friction": (
        0.2,
        lambda b, v: (
            b.task.spec.friction == v
            and b.model.pair_friction[0, 0] == pytest.approx(v * b.randomization["friction_scale"])
        ),
    ),
    "surface_z_m": (
        0.27,
        lambda b, v: b.task.spec.surface_z_m == v and _crown(b)[2] == pytest.approx(_seated_crown(b, v), abs=1e-9),
    ),
    "path_center": (
        (0.55, 0.02),
        lambda b, v: (
            b.task.spec.path_center == v
            and np.allclose(_crown(b)[:2], v)
            and np.allclose(_start_tcp(b)[:2], _planned_start(b.task.spec)[:2], atol=1e-6)
        ),
    ),
    "path_length_m": (
        0.08,
        lambda b, v: (
            b.task.spec.path_length_m == v
            and _start_tcp(b)[1]
            == pytest.approx(
                b.task.spec.path_center[1]
                - (b.task.spec.radius_m + b.task.spec.tool_radius_m) * math.sin(v / (2 * b.task.spec.radius_m)),
                abs=1e-6,
            )
        ),
    ),
    "radius_m": (
        0.6,
        lambda b, v: (
            b.task.spec.radius_m == v
            and b.task.spec.axis_point[2] == pytest.approx(b.task.spec.surface_z_m - v)
            and (b.randomize != "none" or _true_radius(b) == v)
        ),
    ),
    "true_radius_m": (
        by_scheme(
            {"train": [0.55, 0.6], "test": [[0.35, 0.4], [0.7, 0.8]]},
            {"train": [0.55, 0.6], "ood-near": [[0.5, 0.55], [0.6, 0.7]], "ood-far": [[0.35, 0.4], [0.7, 0.8]]},
        ),
        lambda b, v: (
            _in_draw(b, "true_radius_m", v, b.task.spec.radius_m)
            and _true_radius(b) == b.randomization["true_radius_m"]
        ),
    ),
    "surface_offset_m": (
        by_scheme(
            {"train": [-0.0005, 0.0], "test": [-0.003, -0.0025]},
            {"train": [-0.0005, 0.0], "ood-near": [-0.0025, -0.0005], "ood-far": [-0.003, -0.0025]},
        ),
        lambda b, v: (
            _in_draw(b, "surface_offset_m", v, 0.0)
            and _crown(b)[2] == pytest.approx(_seated_crown(b, b.task.spec.surface_z_m), abs=1e-9)
        ),
    ),
    "w_pos": (2.0, lambda b, v: b.task.spec.w_pos == v),
    "w_force": (2.0, lambda b, v: b.task.spec.w_force == v),
    "w_progress": (2.0, lambda b, v: b.task.spec.w_progress == v),
    "force_scale_n": (5.0, lambda b, v: b.task.spec.force_scale_n == v),
    # the timed schedule's (PUMA)
    "contact": (
        False,
        lambda b, v: b.model.npair == 0 and not b.task.contact and not b.interface.reference.force_n.any(),
    ),
    "duration_s": (
        0.6,
        lambda b, v: (
            b.task.spec.duration_s == v and b.interface.reference.steps == round(b.task.spec.total_s / b.control_dt)
        ),
    ),
    "ramp_s": (
        0.2,
        lambda b, v: (
            b.task.spec.ramp_s == v
            and b.interface.reference.phase[round(0.19 / b.control_dt)] == 0
            and b.interface.reference.phase[round(0.21 / b.control_dt)] == 1
        ),
    ),
    # the event schedule's (IRB140)
    "start_gap_m": (
        0.04,
        lambda b, v: b.interface.start_pose.translation[2] == pytest.approx(b.task.spec.start_point[2] + v),
    ),
    "approach_speed_mps": (0.02, lambda b, v: b.task.spec.approach_speed_mps == v),
    "task_duration_s": (6.0, lambda b, v: b.task.spec.task_duration_s == v),
    "max_time_s": (
        10.0,
        lambda b, v: b.task.spec.max_time_s == v and b.task.truncated(v) and not b.task.truncated(v - 0.1),
    ),
}
"""The curved task's kwarg → (a non-default value, a probe of ``env.unwrapped`` after ``reset`` that it carries the
value to what it names). Each applies to the ids whose schedule takes it (:meth:`CurvedTask.kwarg_names`)."""

CURVED_BAD: list[tuple[str, Any]] = [
    ("radius_m", 0.0),
    ("radius_m", -0.5),
    ("radius_m", "large"),
    ("path_length_m", 0.0),
    ("path_length_m", 0.9),  # turns the normal beyond 30° either way
    ("true_radius_m", [0.01, 0.02]),  # the path's ends would not lie over the cylinder
    ("true_radius_m", [0.6, 0.5]),
    ("true_radius_m", 0.5),
    ("true_radius_m", {"train": [0.5, 0.7]}),
    ("true_radius_m", {"train": [0.5, 0.7], "test": [0.6, 0.8]}),  # test overlaps train
    ("true_radius_m", {"train": [0.5, 0.7], "test": [[0.3, 0.4], [-1.0, 0.8]]}),
    ("surface_offset_m", {"train": [0.0, -0.001], "test": [-0.002, -0.001]}),
    ("surface_z_m", 0.0),
    ("path_center", (0.5,)),
    ("force_n", math.nan),
    ("friction", -0.1),
    ("force_scale_n", 0.0),
]
"""Bad values of the curved task's kwargs (each refused with a ``ValueError`` naming its kwarg)."""


def _task_kwargs(env_id: str) -> tuple[str, ...]:
    from fpgym.interfaces import robot_class

    return CurvedTask.kwarg_names(robot_class(gym.spec(env_id).kwargs["robot"]).schedule)


# ------------------------------------------------------------------------------------------------ registration, API
def test_both_ids_are_registered_compositions_of_the_curved_task() -> None:
    assert TASKS["curved"] is CurvedTask
    for env_id, robot in zip(CURVED_IDS, ("puma", "irb140")):
        assert env_id in fpgym.registered_ids()
        env = gym.make(env_id)
        assert env.unwrapped.task.name == "curved" and env.unwrapped.robot_name == robot
        assert env.unwrapped.description.mode == "surface"


def test_every_task_kwarg_has_a_probe_and_a_default() -> None:
    for env_id in CURVED_IDS:
        names = set(_task_kwargs(env_id))
        assert names <= set(KWARG_PROBES), sorted(names - set(KWARG_PROBES))
        assert names <= set(gym.spec(env_id).kwargs), sorted(names - set(gym.spec(env_id).kwargs))


@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id, **short_kwargs(env_id))
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _rollout(env_id: str, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    env = gym.make(env_id, randomize="test", **short_kwargs(env_id))
    rng = np.random.default_rng(seed)
    policy = fpgym.make_expert(env)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(policy(obs) + 0.02 * rng.standard_normal(6).astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
def test_same_seed_same_rollout(env_id: str) -> None:
    a, b, c = (_rollout(env_id, seed, 200) for seed in (3, 3, 4))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
def test_pickle_mid_episode_on_a_drawn_radius_continues_identically(env_id: str) -> None:
    """A clone rebuilds the scene at the nominal radius and must reshape it (ContactEnv.__setstate__)."""
    import pickle

    env = gym.make(env_id, randomize="test", **short_kwargs(env_id))
    obs, info = env.reset(seed=1)
    assert info["randomization"]["true_radius_m"] != env.unwrapped.task.spec.radius_m
    policy = fpgym.make_expert(env)
    for _ in range(60):
        obs, *_ = env.step(policy(obs))
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert _true_radius(clone) == _true_radius(env.unwrapped)
    assert np.array_equal(clone.model.geom_pos[_geom(clone)], env.unwrapped.model.geom_pos[_geom(env.unwrapped)])
    assert_clone_continues_identically(env, policy, obs, 60)


# ------------------------------------------------------------------------------------------------ geometry
@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
@pytest.mark.parametrize("level", LEVELS)
def test_the_true_cylinder_is_seated_on_the_tool_at_the_path_start(env_id: str, level: str) -> None:
    """Whatever the drawn radius, the tip's centre over the path's planned start is one true radius + tool radius
    from the true axis (PUMA: at rest on it, lowered only by the drawn offset; IRB140: start_gap_m above), the site
    is the true crown with z up, and the scene's workpiece is the drawn cylinder."""
    for seed in range(3):
        env = gym.make(env_id, randomize=level)
        base = env.unwrapped
        _, info = env.reset(seed=seed)
        spec, radius = base.task.spec, info["randomization"]["true_radius_m"]
        assert _true_radius(base) == radius and int(base.model.geom_type[_geom(base)]) == mujoco.mjtGeom.mjGEOM_CYLINDER
        top, axis = base.plant.workpiece_frame()
        assert np.allclose(axis, (0.0, 0.0, 1.0))
        axis_point = top - radius * axis
        tip = spec.start_point + np.array([0.0, 0.0, spec.tool_radius_m])  # the tip's centre at the planned start
        offset = info["randomization"]["surface_offset_m"]
        distance = math.hypot(tip[1] - axis_point[1], tip[2] + offset - axis_point[2])  # from the seated axis
        assert distance == pytest.approx(radius + spec.tool_radius_m, abs=1e-12)
        assert np.allclose(base.data.geom_xpos[_geom(base)], axis_point)  # the geom is where the site says
        if spec.timed:  # at rest on it: no force (no penetration)
            assert np.allclose(base.plant.tcp_position(), spec.start_point, atol=1e-9)
            assert base.plant.contact_force()[1] == 0.0


def test_with_truth_plans_between_the_same_ends_on_the_true_surface() -> None:
    env = gym.make("fpgym/PumaCurved-v0", randomize="test")
    env.reset(seed=0)
    base = env.unwrapped
    spec = base.task.spec
    truth = spec.with_truth(base.randomization)
    assert truth.radius_m == base.randomization["true_radius_m"]
    assert np.allclose(truth.start_point, spec.start_point + [0.0, 0.0, base.randomization["surface_offset_m"]])
    assert np.allclose(truth.end_point[:2], spec.end_point[:2])
    assert truth.surface_z_m == pytest.approx(float(_crown(base)[2]))
    nominal = spec.with_truth({})
    assert nominal.surface_z_m == pytest.approx(spec.surface_z_m, abs=1e-15)
    assert nominal.path_length_m == pytest.approx(spec.path_length_m, rel=1e-12)


def test_the_plan_presses_along_the_planned_normal_with_friction_along_the_motion() -> None:
    env = gym.make("fpgym/PumaCurved-v0")
    spec = env.unwrapped.task.spec
    for t in (0.0, 1.0, 2.0, 3.5, 5.0):
        p, v, _, f, _ = spec.sample(t)
        n = spec.normal(p)
        w = spec.desired_wrench(f, p, v)
        assert w @ n == pytest.approx(-f)  # the friction term is tangential
        assert np.linalg.norm(w - (w @ n) * n) == pytest.approx(
            spec.friction * f * np.linalg.norm(v) / math.hypot(np.linalg.norm(v), 1e-3)
        )
        assert np.allclose(spec.force_direction(p, v) * f, w)
        assert abs(n @ v) < 1e-12  # the TCP moves along the surface
    assert math.degrees(math.acos(spec.normal(spec.start_point)[2])) == pytest.approx(math.degrees(spec.half_angle_rad))


def test_feed_runs_along_the_planned_arc() -> None:
    env = gym.make("fpgym/Irb140Curved-v0")
    spec = env.unwrapped.task.spec
    length = spec.path_length_m
    assert np.allclose(spec.feed(0.0), 0.0)
    assert np.allclose(spec.start_point + spec.feed(length), spec.end_point)
    assert spec.feed(length / 2)[2] == pytest.approx(spec.surface_z_m - spec.start_point[2])  # over the crown
    h = 1e-6
    for s in (0.01, 0.05, 0.09):
        assert np.allclose((spec.feed(s + h) - spec.feed(s - h)) / (2 * h), spec.feed_tangent(s), atol=1e-6)


def _meas(task: CurvedTask, tcp: np.ndarray, force: np.ndarray, contact: bool = True) -> Measurement:
    crown = np.array([*task.spec.path_center, task.spec.surface_z_m + task._rise])
    return Measurement(1.0, tcp, force, 0.0, 10 if contact else 0, 10, crown, np.array([0.0, 0.0, 1.0]))


@pytest.mark.parametrize("timed", [True, False])
def test_errors_are_measured_in_the_true_surface_frame(timed: bool) -> None:
    """On a drawn radius: a tool on the true surface at angle ψ pressing F along the true normal measures F; moved
    along that normal by d it measures ``normal_offset_m`` + d; moved along x by e it measures e1 = e."""
    env = gym.make("fpgym/PumaCurved-v0" if timed else "fpgym/Irb140Curved-v0", randomize="test")
    env.reset(seed=2)
    task = env.unwrapped.task
    radius, r = task._radius, task.spec.tool_radius_m
    psi = 0.5 * task._half
    n = np.array([0.0, math.sin(psi), math.cos(psi)])
    crown = np.array([*task.spec.path_center, task.spec.surface_z_m + task._rise])
    tip = crown - radius * np.array([0.0, 0.0, 1.0]) + (radius + r) * n
    tcp = tip - [0.0, 0.0, r]
    k = task.steps // 2 if timed else 5
    base = task.update(k, _meas(task, tcp, -3.0 * n))
    assert base["force_n"] == pytest.approx(3.0)
    assert base["progress_m"] == pytest.approx(radius * (psi + task._half))
    lifted = task.update(k, _meas(task, tcp + 1e-4 * n, -3.0 * n))
    assert lifted["normal_offset_m"] - base["normal_offset_m"] == pytest.approx(1e-4, rel=1e-3)
    if timed:
        assert lifted["pos_err_m"] == pytest.approx(base["pos_err_m"], abs=1e-9)  # normal motion is not e1
    across = task.update(k, _meas(task, tcp + [2e-4, 0.0, 0.0], -3.0 * n))
    if timed:
        assert across["pos_err_m"] ** 2 == pytest.approx(
            base["pos_err_m"] ** 2 + 4e-8 + 4e-4 * (tcp[0] - task._p[k][0]), abs=1e-12
        )
    else:
        assert across["pos_err_m"] == pytest.approx(2e-4) and base["pos_err_m"] == pytest.approx(0.0, abs=1e-12)


# ------------------------------------------------------------------------------------------------ the generic hook
@pytest.mark.parametrize(
    "kind, size",
    [
        ("sphere", (0.3, 0.0, 0.0)),
        ("capsule", (0.2, 0.5, 0.0)),
        ("cylinder", (0.7, 0.1, 0.0)),
        ("box", (0.1, 0.2, 0.3)),
        ("ellipsoid", (0.1, 0.4, 0.2)),
    ],
)
def test_shape_workpiece_sets_the_bounds_the_compiler_would(kind: str, size: tuple[float, float, float]) -> None:
    from fpgym.plant.base import ScenePlant

    def compiled(geom_size: str) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(
            f'<mujoco><worldbody><body name="workpiece"><joint type="slide"/><geom name="workpiece_top" type="{kind}" '
            f'size="{geom_size}"/><site name="workpiece_top"/></body></worldbody></mujoco>'
        )

    target = compiled(" ".join(f"{x:g}" for x in size if x) or "0.1")
    plant = ScenePlant.__new__(ScenePlant)  # the hook reads only the model and the site
    plant.model = compiled({"sphere": "0.1", "capsule": "0.1 0.1", "cylinder": "0.1 0.1"}.get(kind, "0.1 0.1 0.1"))
    plant.workpiece_site = 0
    plant.shape_workpiece(size, (0.0, 0.1, -0.2), (0.0, 0.02, 0.05))
    m = plant.model
    assert np.allclose(m.geom_rbound, target.geom_rbound) and np.allclose(m.geom_aabb, target.geom_aabb)
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    # their own positions, not their body's frame or centre of mass (MuJoCo's shortcut for a compiled pose)
    assert np.allclose(data.geom_xpos[0], (0.0, 0.1, -0.2)) and np.allclose(data.site_xpos[0], (0.0, 0.02, 0.05))


def test_the_other_tasks_do_not_reshape_their_workpiece() -> None:
    from fpgym.tasks.base import Task

    for name, cls in TASKS.items():
        if name != "curved":
            assert cls.shape is Task.shape  # the contract's no-op default


# ------------------------------------------------------------------------------------------------ kwargs
BAD_CASES = [(e, n, v) for e in CURVED_IDS for n, v in CURVED_BAD]


@pytest.mark.parametrize(
    "env_id, name, value", BAD_CASES, ids=[f"{e.split('/')[1]}-{n}={v!r}" for e, n, v in BAD_CASES]
)
def test_bad_kwarg_is_a_value_error_naming_it(env_id: str, name: str, value: Any) -> None:
    with pytest.raises(ValueError, match=name):
        gym.make(env_id, **{name: value})


def test_the_other_schedules_kwargs_and_the_flat_tasks_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="start_gap_m"):
        gym.make("fpgym/PumaCurved-v0", start_gap_m=0.05)
    with pytest.raises(ValueError, match="duration_s"):
        gym.make("fpgym/Irb140Curved-v0", duration_s=6.0)
    with pytest.raises(ValueError, match="surface_tilt_deg"):
        gym.make("fpgym/PumaCurved-v0", surface_tilt_deg=(1.0, 2.0))
    with pytest.raises(ValueError, match="radius_m"):
        gym.make("fpgym/PumaPolish-v0", radius_m=0.5)


# ------------------------------------------------------------------------------------------------ scores
EXPERT_SEEDS = {"fpgym/PumaCurved-v0": range(2), "fpgym/Irb140Curved-v0": range(4)}
"""Seeds per level of the expert test (PUMA episodes are 6 s of simulated time at 0.1 ms: 2 seeds; the 10-seed
table is in docs/curved.md)."""


@pytest.mark.slow
@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
def test_the_experts_succeed_where_they_should(env_id: str) -> None:
    """The expert and the privileged controller succeed on every seed of ``none`` and ``train``; on ``test`` the
    privileged one does (the expert's gap: tests/tasks/test_scores.py)."""
    seeds = EXPERT_SEEDS[env_id]
    jobs = [
        (env_id, policy, seed, level)
        for level in LEVELS
        for policy in ("expert", "privileged")
        for seed in seeds
        if not (level == "test" and policy == "expert")
    ]
    rows = [row for row, _ in run_jobs(jobs, workers=2, progress=False)]
    failed = [(j, round(r["force_err_rms_n"], 3), r["pos_err_max_m"]) for j, r in zip(jobs, rows) if not r["success"]]
    assert not failed, failed


@pytest.mark.slow
@pytest.mark.parametrize("env_id", per_id(CURVED_IDS))
def test_trivial_policies_never_succeed(env_id: str) -> None:
    jobs = [(env_id, policy, seed, level) for policy in ("random", "zero") for seed in range(2) for level in LEVELS]
    rows = [row for row, _ in run_jobs(jobs, workers=2, progress=False)]
    assert not any(r["success"] for r in rows), [j for j, r in zip(jobs, rows) if r["success"]]
