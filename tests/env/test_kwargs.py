"""Every documented kwarg of every id reaches what it names — the compiled model, the plant, the interface or the
task — after ``reset``, at every randomisation level (the randomiser draws around the kwarg, never over it); a
kwarg of another task is refused, naming it; bad values are refused with a ``ValueError`` that names the kwarg."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_IDS, FAST_IDS, by_scheme, per_id, short_kwargs

import fpgym
from fpgym.interfaces import ROBOTS
from fpgym.randomization import robot_ranges
from fpgym.registration import levels_of

TILT_V1 = {"train": [-0.5, 0.5], "ood-near": [[-1.0, -0.5], [0.5, 1.0]], "ood-far": [[-2.0, -1.0], [1.0, 2.0]]}
"""A ``-v1`` tilt table [deg] for the probes: the ``-v0`` pair (0.5, 2.0)'s ranges, ``test`` split in two."""
Probe = Callable[[Any, Any], bool]  # (env.unwrapped, value) -> carries it?


def _scaled(base: Any, key: str) -> float:
    return base.randomization[key]


def _site(base: Any) -> np.ndarray:
    """The workpiece's reference point with its drawn tilt undone (it turns about x through the path's start,
    raised by the PUMA's height offset; the IRB140's offset moves along its tilted spring)."""
    point = base.plant.workpiece_frame()[0].copy()
    theta = base.randomization.get("surface_tilt_rad", 0.0)
    if theta == 0.0:
        return point
    pivot = np.asarray(base.task.spec.start_point, dtype=float)
    if base.robot_name == "puma":
        pivot[2] += base.randomization.get("surface_offset_m", 0.0)
    c, s = math.cos(theta), math.sin(theta)
    back = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])  # the tilt's inverse
    return pivot + back @ (point - pivot)


def _tilt(base: Any, value: Any) -> bool:
    """The drawn tilt is within its level's range and turns the workpiece's normal by it about x (a ``-v0`` pair of
    magnitudes, or a table of levels in degrees)."""
    theta = base.randomization.get("surface_tilt_rad", 0.0)
    normal = base.plant.workpiece_frame()[1]
    if isinstance(value, dict):
        item = value.get(base.randomize, [])
        intervals = item if item and isinstance(item[0], (list, tuple)) else [item]
        deg = math.degrees(theta)
        in_range = theta == 0.0 if base.randomize == "none" else any(a <= deg <= b for a, b in intervals)
    else:
        lo, hi = (math.radians(v) for v in value)
        in_range = {"none": theta == 0.0, "train": abs(theta) <= lo, "test": lo <= abs(theta) <= hi}[base.randomize]
    return in_range and math.atan2(-normal[1], normal[2]) == pytest.approx(theta, abs=1e-9)


def _offset(base: Any, value: Any) -> bool:
    """The drawn height offset lies in its level's interval (a pair: at every level; a table: 0 at ``none``)."""
    drawn = base.randomization["surface_offset_m"]
    if isinstance(value, dict):
        if base.randomize == "none":
            return drawn == 0.0
        lo, hi = value[base.randomize]
    else:
        lo, hi = value
    return lo <= drawn <= hi


def _spec(name: str) -> Probe:
    return lambda b, v: getattr(b.task.spec, name) == pytest.approx(v)


def _own_scene_of(env_id: str, tmp: Path) -> Path:
    """A copy of the id's own scene template under another model name, as a path object (your own template)."""
    robot, task = gym.spec(env_id).kwargs["robot"], gym.spec(env_id).kwargs["task"]
    path = tmp / "my_scene.xml"
    text = (Path(fpgym.resources.envs_dir()) / "scenes" / f"{robot}_{_SCENES.get(task, task)}.xml").read_text()
    path.write_text(text.replace('<mujoco model="', '<mujoco model="mine_'))
    return path


_SCENES = {"deburr": "polish"}  # the tasks whose workpiece is another's


def _frame(base: Any) -> np.ndarray:
    return base.render()


# kwarg → (a non-default value, or a function of the id and a temp dir giving one; the probe)
PUMA: dict[str, tuple[Any, Probe]] = {
    "path": (
        "circle",
        lambda b, v: b.task.spec.path == v and np.ptp(b.interface.reference.p[:, 0]) > 0.05,
    ),  # leaves x = const
    "arm": (
        "puma560",
        lambda b, v: (
            b.interface.robot.name.startswith("puma560")
            and b.model.body_mass[b.model.body("link2").id] == pytest.approx(17.4 * _scaled(b, "mass_scale"))
        ),
    ),
    "path_length_m": (
        0.15,
        lambda b, v: (
            b.task.spec.path_length_m == v and np.ptp(b.interface.reference.p[:, 1]) == pytest.approx(v, abs=1e-9)
        ),
    ),
    "circle_radius_m": (0.06, _spec("circle_radius_m")),
    "surface_offset_m": (
        by_scheme(
            {"train": [-5e-4, 0.0], "test": [-3e-3, -2e-3]},
            {"train": [-5e-4, 0.0], "ood-near": [-2e-3, -1e-3], "ood-far": [-3e-3, -2e-3]},
        ),
        lambda b, v: _offset(b, v),
    ),
    "force_scale_n": (5.0, _spec("force_scale_n")),
    "start_gap_m": (
        0.02,
        lambda b, v: (
            b.task.spec.start_gap_m == v and b.interface.reference.p[0, 2] == pytest.approx(b.task.spec.surface_z_m + v)
        ),
    ),
    "hole_depth_m": (0.035, lambda b, v: b.model.geom_size[b.model.geom("hole_wall_xp").id][2] == pytest.approx(v / 2)),
    "force_n": (50.0, lambda b, v: b.task.spec.force_n == v and b.interface.reference.force_n[-1] == pytest.approx(v)),
    "friction": (
        0.3,
        lambda b, v: (
            b.task.spec.friction == v and b.model.pair_friction[0, 0] == pytest.approx(v * _scaled(b, "friction_scale"))
        ),
    ),
    "duration_s": (
        0.6,
        lambda b, v: (
            b.interface.reference.steps == round((b.task.spec.total_s) / b.control_dt)
            and (b.task.spec.duration_s == v if b.task.name != "insert" else b.task.spec.descend_s == v / 2)
        ),
    ),
    "ramp_s": (0.2, lambda b, v: (b.task.spec.ramp_s if b.task.name != "insert" else b.task.spec.press_ramp_s) == v),
    "contact": (
        False,
        lambda b, v: b.model.npair == 0 and not b.task.contact and not b.interface.reference.force_n.any(),
    ),
    "surface_z_m": (0.29, lambda b, v: _site(b)[2] == pytest.approx(v + b.randomization["surface_offset_m"])),
    "surface_tilt_deg": (by_scheme((0.5, 2.0), TILT_V1), _tilt),
    "path_center": ((0.6, 0.05), lambda b, v: np.allclose(_site(b)[:2], v) and b.task.spec.path_center == v),
    "timestep": (2e-4, lambda b, v: b.model.opt.timestep == v and b.plant.substeps == 5),
    "control_dt": (
        2e-3,
        lambda b, v: b.control_dt == pytest.approx(v) and b.plant.substeps == round(v / b.model.opt.timestep) >= 8,
    ),
    "scene": (_own_scene_of, lambda b, v: 'model="mine_' in b.plant.xml and b.model.nbody > 8),
    "solref": (
        (0.003, 0.9),
        lambda b, v: (
            np.allclose(b.model.pair_solref[:, 1], 0.9)
            and np.allclose(b.model.pair_solref[:, 0], 0.003 * _scaled(b, "contact_timeconst_scale"))
        ),
    ),
    "solimp": ((0.1, 0.9, 1e-4), lambda b, v: np.allclose(b.model.pair_solimp[:, :3], v)),
    "solreffriction": ((0.04, 0.8), lambda b, v: np.allclose(b.model.pair_solreffriction, v)),
    "impratio": (3.0, lambda b, v: b.model.opt.impratio == v),
    "drive_friction": (
        "none",
        lambda b, v: (
            b.plant.drive_friction == v and not b.model.dof_frictionloss.any() and not b.plant.coulomb_nm.any()
        ),
    ),  # "smooth": tests/plant/test_friction.py
    "w_pos": (2.0, _spec("w_pos")),
    "w_force": (2.0, _spec("w_force")),
    "w_progress": (2.0, _spec("w_progress")),
    "w_ctrl": (0.5, lambda b, v: b.interface.w_ctrl == v),
    "max_contact_force_n": (1000.0, lambda b, v: b.plant.max_contact_force_n == v),
    "init_qpos_noise_rad": (
        1e-3,
        lambda b, v: (
            b.interface.init_qpos_noise_rad == v and not np.allclose(b.plant.q, b.interface.reference.q[0], atol=1e-6)
        ),
    ),
    "randomize": ("train", lambda b, v: b.randomize == v),
    "burr_count": ((2, 2), lambda b, v: len(b.task.burrs.heights_m) == 2),
    "burr_height_m": (
        (3e-4, 4e-4),
        lambda b, v: ((b.task.burrs.heights_m >= 3e-4) & (b.task.burrs.heights_m <= 4e-4)).all(),
    ),
    "burr_width_m": (
        (0.004, 0.005),
        lambda b, v: ((b.task.burrs.widths_m >= 0.004) & (b.task.burrs.widths_m <= 0.005)).all(),
    ),
    "burr_resistance": (0.5, lambda b, v: b.task.spec.burrs.resistance == v),
    "burr_preston": (2e-3, lambda b, v: b.task.spec.burrs.preston == v),
    "insert_depth_m": (
        0.025,
        lambda b, v: (
            b.task.spec.insert_depth_m == v
            and b.interface.reference.p[-1, 2] == pytest.approx(b.task.spec.surface_z_m - v)
        ),
    ),
    "hole_clearance_m": (
        3e-4,
        lambda b, v: (
            b.task.spec.clearance_m == pytest.approx(v)
            and b.model.geom_pos[b.model.geom("hole_wall_yp").id][1]
            - b.model.geom_size[b.model.geom("hole_wall_yp").id][1]
            == pytest.approx(0.01 + v)
        ),
    ),
    "render_mode": ("rgb_array", lambda b, v: b.render_mode == v and _frame(b).ndim == 3),
    "width": (64, lambda b, v: _frame(b).shape[1] == v),
    "height": (48, lambda b, v: _frame(b).shape[0] == v),
    "camera": ("closeup", lambda b, v: b._camera == v and _frame(b).std() > 5),
    "wrist_sensor": (
        True,
        lambda b, v: (
            b.observation_space.shape == (51,) and "wrist_wrench" in b.obs_layout and b.interface.sensor is not None
        ),
    ),
    "ft_noise_n": (0.3, lambda b, v: np.allclose(b.interface.sensor.std[:3], v)),
    "ft_noise_nm": (0.03, lambda b, v: np.allclose(b.interface.sensor.std[3:], v)),
    "ft_bias_n": (
        0.2,
        lambda b, v: b.interface.sensor.params.bias_n == v and (np.abs(b.interface.sensor.bias[:3]) <= v).all(),
    ),
    "ft_bias_nm": (0.01, lambda b, v: b.interface.sensor.params.bias_nm == v),
    "ft_cutoff_hz": (
        50.0,
        lambda b, v: b.interface.sensor.alpha == pytest.approx(b.control_dt / (b.control_dt + 1 / (2 * math.pi * v))),
    ),
}

IRB140: dict[str, tuple[Any, Probe]] = {
    "force_n": (2.0, lambda b, v: b.task.spec.force_n == v),
    "friction": (
        0.2,
        lambda b, v: (
            b.task.spec.friction == v and b.model.pair_friction[0, 0] == pytest.approx(v * _scaled(b, "friction_scale"))
        ),
    ),
    "stiffness_n_per_m": (
        500.0,
        lambda b, v: np.allclose(
            b.model.jnt_stiffness[6:9] if b.task.name == "insert" else b.model.jnt_stiffness[6:],
            v * _scaled(b, "stiffness_scale"),
        ),
    ),
    "damping_n_s_per_m": (
        3.0,
        lambda b, v: np.allclose(b.model.dof_damping[6:9] if b.task.name == "insert" else b.model.dof_damping[6:], v),
    ),
    "surface_z_m": (
        0.24,
        lambda b, v: (
            b.task.spec.surface_z_m == v
            and _site(b)[2] == pytest.approx(v + b.randomization.get("surface_offset_m", 0.0), abs=2e-4)
        ),
    ),
    "surface_offset_m": ((0.001, 0.004), lambda b, v: _offset(b, v)),
    "force_scale_n": (0.25, _spec("force_scale_n")),
    "scene": (_own_scene_of, lambda b, v: 'model="mine_' in b.plant.xml and b.model.nbody > 8),
    "solref": ((0.003, 0.9), lambda b, v: np.allclose(b.model.pair_solref[:, :2], v)),
    "solimp": ((0.1, 0.9, 1e-4), lambda b, v: np.allclose(b.model.pair_solimp[:, :3], v)),
    "solreffriction": ((0.04, 0.8), lambda b, v: np.allclose(b.model.pair_solreffriction, v)),
    "impratio": (3.0, lambda b, v: b.model.opt.impratio == v),
    "surface_tilt_deg": (by_scheme((0.5, 2.0), TILT_V1), _tilt),
    "path_center": (
        (0.48, 0.01),
        lambda b, v: (
            b.task.spec.path_center == v
            and np.allclose(
                b.plant.tcp_position()[:2],
                (v[0], v[1] - b.task.spec.path_length_m / 2) if b.task.mode == "surface" else v,
                atol=2e-3,
            )
        ),
    ),
    "start_gap_m": (
        0.04,
        lambda b, v: b.interface.start_pose.translation[2] == pytest.approx(b.task.spec.surface_z_m + v),
    ),
    "path_length_m": (0.08, _spec("path_length_m")),
    "approach_speed_mps": (0.02, _spec("approach_speed_mps")),
    "task_duration_s": (6.0, _spec("task_duration_s")),
    "timestep": (2.5e-4, lambda b, v: b.model.opt.timestep == v and b.plant.substeps == 120),
    "control_dt": (0.02, lambda b, v: b.control_dt == pytest.approx(v) and b.plant.substeps == 40),
    "latency_steps": (1, lambda b, v: b.plant.latency_steps == 1),
    "ft_noise_n": (0.1, lambda b, v: np.allclose(b.interface.sensor.std[:3], v * _scaled(b, "sensor_noise_scale"))),
    "ft_noise_nm": (0.004, lambda b, v: np.allclose(b.interface.sensor.std[3:], v * _scaled(b, "sensor_noise_scale"))),
    "ft_bias_n": (
        0.2,
        lambda b, v: (
            b.interface.sensor.params.bias_n == v
            and (np.abs(b.interface.sensor.bias[:3]) <= v * _scaled(b, "sensor_bias_scale")).all()
        ),
    ),
    "ft_bias_nm": (
        0.004,
        lambda b, v: (
            b.interface.sensor.params.bias_nm == v
            and (np.abs(b.interface.sensor.bias[3:]) <= v * _scaled(b, "sensor_bias_scale")).all()
        ),
    ),
    "ft_cutoff_hz": (
        5.0,
        lambda b, v: b.interface.sensor.alpha == pytest.approx(b.control_dt / (b.control_dt + 1 / (2 * math.pi * v))),
    ),
    "max_time_s": (10.0, _spec("max_time_s")),
    "w_force": (2.0, _spec("w_force")),
    "w_pos": (2.0, _spec("w_pos")),
    "w_progress": (2.0, _spec("w_progress")),
    "w_ctrl": (0.5, lambda b, v: b.interface.w_ctrl == v),
    "max_contact_force_n": (150.0, lambda b, v: b.plant.max_contact_force_n == v),
    "hole_clearance_m": (
        4e-4,
        lambda b, v: (
            b.task.spec.hole_half_width_m == pytest.approx(0.01 + v)
            and b.model.geom_pos[b.model.geom("hole_wall_yp").id][1]
            - b.model.geom_size[b.model.geom("hole_wall_yp").id][1]
            == pytest.approx(0.01 + v)
        ),
    ),
    "hole_depth_m": (0.035, lambda b, v: b.model.geom_size[b.model.geom("hole_wall_xp").id][2] == pytest.approx(v / 2)),
    "insert_depth_m": (0.025, _spec("insert_depth_m")),
    "hole_offset_range_m": (
        0.002,
        lambda b, v: (
            b.task.spec.hole_offset_range_m == v
            and max(abs(b.randomization["hole_offset_x_m"]), abs(b.randomization["hole_offset_y_m"])) <= v
        ),
    ),
    "hole_tilt_range_deg": (
        (1.0, 2.0),
        lambda b, v: (
            1.0 <= abs(b.randomization["hole_tilt_deg"]) <= 2.0
            and b.task.spec.hole_tilt_range_rad == pytest.approx(tuple(map(math.radians, v)))
        ),
    ),
    "randomize": (lambda env_id, tmp: levels_of(env_id)[-1], lambda b, v: b.randomize == v),
    "burr_count": ((2, 2), lambda b, v: len(b.task.burrs.heights_m) == 2),
    "burr_height_m": (
        (3e-4, 4e-4),
        lambda b, v: ((b.task.burrs.heights_m >= 3e-4) & (b.task.burrs.heights_m <= 4e-4)).all(),
    ),
    "burr_width_m": (
        (0.004, 0.005),
        lambda b, v: ((b.task.burrs.widths_m >= 0.004) & (b.task.burrs.widths_m <= 0.005)).all(),
    ),
    "burr_resistance": (1.0, lambda b, v: b.task.spec.burrs.resistance == v),
    "burr_preston": (0.04, lambda b, v: b.task.spec.burrs.preston == v),
    "render_mode": ("rgb_array", lambda b, v: b.render_mode == v and _frame(b).ndim == 3),
    "width": (64, lambda b, v: _frame(b).shape[1] == v),
    "height": (48, lambda b, v: _frame(b).shape[0] == v),
    "camera": ("closeup", lambda b, v: b._camera == v and _frame(b).std() > 5),
}
PUMA_SENSOR = {"ft_noise_n", "ft_noise_nm", "ft_bias_n", "ft_bias_nm", "ft_cutoff_hz"}
"""The PUMA's wrist-sensor kwargs: they reach the sensor of ``wrist_sensor=True``."""
RENDERED = {"width", "height", "camera"}  # probed on a rendering env (render_mode="rgb_array", small frames)
TABLES = {"puma": PUMA, "irb140": IRB140}
"""Robot → the probes of its kwargs and of the first three tasks' on it; a robot added beside them brings its
table as ``KWARG_PROBES`` in ``tests/<layer>/test_<robot>.py`` (:func:`own_probes`, below)."""


def _robot(env_id: str) -> str:
    return gym.spec(env_id).kwargs["robot"]


def _table(env_id: str) -> dict[str, tuple[Any, Probe]]:
    """The robot's table, then the probes of the id's task where it brings its own (they override)."""
    return {**TABLES[_robot(env_id)], **TASK_PROBES.get(gym.spec(env_id).kwargs["task"], {})}


def _documented(env_id: str) -> list[str]:
    from fpgym.registration import known_kwargs

    return [k for k in known_kwargs(env_id) if k not in ("robot", "task")]


def _docstrings(env_id: str) -> str:
    from fpgym.env import ContactEnv
    from fpgym.interfaces import robot_class
    from fpgym.tasks import task_class

    spec = gym.spec(env_id).kwargs
    task = task_class(spec["task"])
    own = [c.__dict__["from_kwargs"].__func__.__doc__ for c in task.__mro__ if "from_kwargs" in c.__dict__]
    return "\n".join(
        str(d) for d in (ContactEnv.__doc__, robot_class(spec["robot"]).from_kwargs.__doc__, task.__doc__, *own)
    )  # a task's own and those it inherits


def own_probes(names: Any) -> dict[str, dict[str, tuple[Any, Probe]]]:
    """Name → ``KWARG_PROBES`` of the test module ``tests/<layer>/test_<name>.py`` of each name that has one."""
    from conftest import part_tables

    return part_tables("KWARG_PROBES", names)


def _task_probes() -> dict[str, dict[str, tuple[Any, Probe]]]:
    from fpgym.tasks import TASKS

    return own_probes(TASKS)


RANDOMIZATION_PROBE: tuple[Any, Probe] = (
    lambda env_id, tmp: gym.spec(env_id).kwargs["randomization"],  # the class default is "v0": v1 must arrive
    lambda b, v: b.interface.scheme == v and b.interface.ranges == robot_ranges(b.robot_name, v),
)
"""The level scheme (the robot kwarg ``randomization``) reaches the interface: its ranges are its robot file's table
of it."""
for _probes in TABLES.values():
    _probes["randomization"] = RANDOMIZATION_PROBE

TASK_PROBES: dict[str, dict[str, tuple[Any, Probe]]] = _task_probes()
"""Task name → probes of its kwargs, for a task whose kwargs the tables above do not probe: a task added beside
polishing, deburring and insertion brings them as ``KWARG_PROBES`` in its own test module,
``tests/<layer>/test_<task>.py`` (found by its name)."""
TABLES.update({robot: probes for robot, probes in own_probes(ROBOTS).items() if robot not in TABLES})
CASES = [(env_id, name) for env_id in ENV_IDS for name in _documented(env_id)]
FAST_LEVEL = "-far"
"""The (end of the name of the) level the kwargs of the fast tier's ids (conftest.FAST_IDS) are probed at
(``ood-far``): the widest draws, so the randomiser's
draws and the kwarg meet there. Every other id and level is the slow tier's (``randomize`` itself is probed at its
own value): ``none`` and the widest out-of-distribution level (:func:`_probed_levels`)."""


def _probed_levels(env_id: str) -> tuple[str, ...]:
    """The levels a kwarg is probed at: ``none`` (nothing drawn: the kwarg as given) and the id's last (``test`` on
    ``-v0``, ``ood-far`` on ``-v1``: the widest draws around it). ``train`` and ``ood-near`` draw from the same tables
    through the same code, between the two."""
    own = levels_of(env_id)
    return (own[0], own[-1])


LEVEL_CASES = [
    pytest.param(
        env_id,
        name,
        level,
        id=f"{env_id.split('/')[1]}-{name}" + ("" if name == "randomize" else f"-{level}"),
        marks=() if env_id in FAST_IDS and (level.endswith(FAST_LEVEL) or level == "-") else pytest.mark.slow,
    )
    for env_id, name in CASES
    for level in (("-",) if name == "randomize" else _probed_levels(env_id))
]


def test_every_documented_kwarg_has_a_probe() -> None:
    for env_id in ENV_IDS:
        missing = set(_documented(env_id)) - set(_table(env_id))
        assert not missing, f"{env_id}: kwargs without a probe: {sorted(missing)}"
        doc = _docstrings(env_id)
        for name in _documented(env_id):
            assert name in doc, f"{env_id}: {name} is documented neither by its robot nor by its task"


@pytest.mark.parametrize("env_id, name, level", LEVEL_CASES)
def test_kwarg_reaches_what_it_names(env_id: str, name: str, level: str, tmp_path: Path) -> None:
    """At every level (one test each; ``randomize`` at its own value)."""
    value, probe = _table(env_id)[name]
    if callable(value):
        value = value(env_id, tmp_path)
    short = {k: v for k, v in short_kwargs(env_id).items() if k != name}
    if name in RENDERED:
        short = {**short, "render_mode": "rgb_array", "width": 64, "height": 48}
    if name in PUMA_SENSOR and _robot(env_id) == "puma":
        short = {**short, "wrist_sensor": True}
    kwargs = {**short, name: value} if name == "randomize" else {**short, name: value, "randomize": level}
    env = gym.make(env_id, **kwargs)
    env.reset(seed=3)
    assert probe(env.unwrapped, value), f"{env_id}: {name}={value!r} at level {kwargs['randomize']}"
    env.close()


@pytest.mark.parametrize("env_id", per_id())
def test_a_kwarg_of_another_robot_or_task_is_refused_naming_it(env_id: str) -> None:
    """Every kwarg some other id takes and this one does not (``burr_count`` on polishing, ``wrist_sensor`` on the
    IRB140, ``path`` on insertion, ...) is refused in one line naming it: it would reach nothing."""
    own = set(_documented(env_id)) | {"robot", "task"}
    foreign = sorted({k for other in ENV_IDS for k in _documented(other)} - own)
    assert foreign
    for name in foreign:
        with pytest.raises(ValueError, match=f"takes no kwarg '{name}'") as err:
            gym.make(env_id, **{name: gym.spec(next(e for e in ENV_IDS if name in _documented(e))).kwargs[name]})
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("env_id", per_id())
def test_task_kwarg_switches_the_task(env_id: str) -> None:
    """``task=`` composes the id's robot with that task (its kwargs from the id, the rest from that composition's
    spec file), or refuses — naming them — kwargs of the id that the other task does not take."""
    from fpgym.interfaces import robot_class
    from fpgym.tasks import TASKS

    spec = gym.spec(env_id).kwargs
    robot_cls = robot_class(spec["robot"])
    built = 0
    for task, cls in TASKS.items():
        foreign = sorted(
            set(spec) - {"robot", "task"} - set(robot_cls.kwarg_names()) - set(cls.kwarg_names(robot_cls.schedule))
        )
        if foreign:
            with pytest.raises(ValueError, match="|".join(foreign)):
                gym.make(env_id, task=task)
            continue
        env = gym.make(env_id, task=task)
        env.reset(seed=0)
        assert env.unwrapped.task.name == task
        built += 1
    assert built >= 1


BAD = [
    ("force_n", -1.0),
    ("force_n", math.nan),
    ("force_n", math.inf),
    ("force_n", "100"),
    ("timestep", "fast"),
    ("timestep", 0.0),
    ("control_dt", -1e-3),
    ("max_contact_force_n", 0.0),
    ("max_contact_force_n", -5.0),
    ("friction", -0.1),
    ("w_pos", math.nan),
]
BAD_PUMA = [
    ("duration_s", 0.0),
    ("duration_s", -1.0),
    ("ramp_s", -0.1),
    ("solref", (math.nan, 1.0)),
    ("solimp", (0.05, math.nan, 1e-4)),
    ("solreffriction", (0.05,)),
    ("impratio", 0.0),
    ("impratio", math.inf),
    ("drive_friction", "coulomb"),
    ("path_center", (5.0, 0.0)),
    ("path_center", "middle"),
    ("path", "spiral"),
    ("arm", "kuka"),
    ("robot", "kuka"),
    ("init_qpos_noise_rad", -1.0),
    ("surface_offset_m", {"train": (0.0, 1.0)}),
    ("force_scale_n", 0.0),
]
BAD_IRB140 = [
    ("stiffness_n_per_m", 0.0),
    ("stiffness_n_per_m", -300.0),
    ("damping_n_s_per_m", 0.0),
    ("ft_cutoff_hz", 0.0),
    ("ft_cutoff_hz", -10.0),
    ("ft_noise_n", -0.1),
    ("max_time_s", 0.0),
    ("path_center", (3.0, 0.0)),
    ("latency_steps", 2),
    ("latency_steps", 0.5),
    ("start_gap_m", 0.0),
    ("surface_z_m", 0.0),
    ("task", "weld"),
]
BAD_INSERT = [
    ("hole_tilt_range_deg", (5.0, 3.0)),
    ("hole_tilt_range_deg", 4.0),
    ("hole_clearance_m", 0.0),
    ("insert_depth_m", 0.05),
]  # (max < min), not a pair, no clearance, deeper than the hole
BAD_ROBOT = {"puma": BAD_PUMA, "irb140": BAD_IRB140}
BAD_CASES = [
    (e, n, v) for e in ENV_IDS for n, v in BAD + BAD_ROBOT[_robot(e)] if n in _documented(e) + ["robot", "task"]
]
BAD_CASES += [("fpgym/Irb140Insert-v0", n, v) for n, v in BAD_INSERT]


@pytest.mark.parametrize(
    "env_id, name, value", BAD_CASES, ids=[f"{e.split('/')[1]}-{n}={v!r}" for e, n, v in BAD_CASES]
)
def test_bad_kwarg_is_a_value_error_naming_it(env_id: str, name: str, value: Any) -> None:
    with pytest.raises(ValueError, match=name):
        gym.make(env_id, **{name: value})


def test_out_of_reach_is_refused_before_any_ik() -> None:
    """The reach check needs no inverse kinematics: it is refused at once, with the distance."""
    with pytest.raises(ValueError, match="reach"):
        gym.make("fpgym/PumaPolish-v0", path_center=(1.2, 0.0))
    with pytest.raises(ValueError, match="reach"):
        gym.make("fpgym/PumaInsert-v0", path_center=(0.0, 1.5))


def test_command_line_kwargs_are_literals_or_strings() -> None:
    from fpgym.validation import parse_kwargs

    assert parse_kwargs(["force_n=50", "path=circle", "wrist_sensor=True", "solref=[0.01, 1]"]) == {
        "force_n": 50,
        "path": "circle",
        "wrist_sensor": True,
        "solref": [0.01, 1],
    }
    for bad in (["force_n"], ["=3"]):
        with pytest.raises(ValueError, match="KEY=VALUE"):
            parse_kwargs(bad)


@pytest.mark.parametrize("env_id", per_id())
def test_unknown_kwargs_are_refused_in_one_line_naming_them(env_id: str) -> None:
    from fpgym.registration import check_kwargs, known_kwargs

    known = known_kwargs(env_id)
    assert "randomize" in known and "self" not in known
    check_kwargs(env_id, {name: None for name in known})  # every robot, task and env argument is a kwarg
    with pytest.raises(
        ValueError,
        match=r"takes no kwarg 'force_newtons' \(did you mean 'force_n'\?\), 'nosuch'; "
        "it takes ",
    ):
        check_kwargs(env_id, {"nosuch": 1, "force_newtons": 2, "randomize": "train"})
    with pytest.raises(ValueError, match="unknown env"):
        check_kwargs(env_id.rsplit("-v", 1)[0] + "-v9", {})


@pytest.mark.parametrize(
    "script",
    [
        "baselines/evaluate.py",
        "baselines/collect_demos.py",
        "baselines/contact_grid.py",
        "baselines/reproduce_filaretov2013.py",
        "baselines/friction_probe.py",
    ],
)
def test_scripts_refuse_an_unknown_kwarg_before_running(script: str, tmp_path, monkeypatch) -> None:
    from conftest import run_main

    monkeypatch.chdir(tmp_path)  # where a script would write by default
    proc = run_main(script, "--set", "nosuch=1", check=False)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "takes no kwarg 'nosuch'" in proc.stderr.splitlines()[-1]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_command_line_kwargs_are_parsed_and_checked_for_every_id() -> None:
    from fpgym.registration import command_line_kwargs

    ids = ["fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0"]
    assert command_line_kwargs(["force_n=50", "friction=0.2"], ids) == {"force_n": 50, "friction": 0.2}
    assert command_line_kwargs(["randomize=test"], ids) == {"randomize": "test"}  # no level flag: a kwarg
    with pytest.raises(ValueError, match="with --level, not --set"):
        command_line_kwargs(["randomize=test"], ids, "--level")
    with pytest.raises(ValueError, match="Irb140Polish-v0 takes no kwarg 'wrist_sensor'"):
        command_line_kwargs(["wrist_sensor=True"], ids)  # a PUMA kwarg, not the IRB140's
    with pytest.raises(ValueError, match="KEY=VALUE"):
        command_line_kwargs(["force_n"], ids)
