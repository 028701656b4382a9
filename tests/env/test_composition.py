"""One house: every id is a composition of a robot and a task whose defaults live only in its spec file.

Each id is built from its TOML alone (not through Gymnasium's registry) and every robot and task parameter is
read back from what was built and compared with the file's value; with the spec files hidden, no part has a
default of its own; a robot and a task meet in one call (``make_env``) and refuse what neither takes.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from conftest import per_id

from fpgym.env import ContactEnv, make_env, make_task
from fpgym.registration import known_kwargs
from fpgym.resources import load_specs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SPECS = {spec["id"]: spec for spec in load_specs()}


def _file_kwargs(env_id: str) -> dict[str, Any]:
    """The id's kwargs as its spec files write them: its robot's file (``envs/robots/<robot>.toml``: ``[kwargs]``,
    then ``[task]``, then for a ``-v1`` id ``[kwargs-v1]`` and ``[task-v1]``) under the id's own (``envs/<id>.toml``),
    read here with ``tomllib`` (not through fpgym's loader)."""
    from fpgym.resources import envs_dir

    with (envs_dir() / SPECS[env_id]["file"]).open("rb") as f:
        own = tomllib.load(f)["kwargs"]
    robot = envs_dir() / "robots" / f"{own['robot']}.toml"
    with robot.open("rb") as f:
        base = tomllib.load(f)
    newer = env_id.endswith("-v1")
    return {
        **base["kwargs"],
        **base.get("task", {}),
        **(base.get("kwargs-v1", {}) if newer else {}),
        **(base.get("task-v1", {}) if newer else {}),
        **own,
    }


def _springs(b: Any) -> np.ndarray:
    return b.interface._nominal["jnt_stiffness"][b.interface._springs]


def _levels(draw: Any, scale: float = 1.0) -> dict[str, Any]:
    """A table of levels as a file writes it (one interval plain, several as a list)."""

    def shown(intervals: Any) -> Any:
        out = [[a * scale, b * scale] for a, b in intervals]
        return out[0] if len(out) == 1 else out

    return {"train": [x * scale for x in draw.train], **{lv: shown(v) for lv, v in draw.ood.items()}}


def _offset(b: Any) -> Any:
    draw = b.task.spec.surface_offset
    return [draw.low, draw.high] if hasattr(draw, "low") else _levels(draw)


def _tilt(b: Any) -> Any:
    draw = b.task.spec.surface_tilt
    if not hasattr(draw, "train"):
        return [0.0, 0.0]
    if "test" in draw.ood:  # -v0: (train max, test max)
        return [math.degrees(draw.train[1]), math.degrees(draw.test[1][1])]
    return _levels(draw, 180.0 / math.pi)


def _insert_duration(b: Any) -> float:
    return 2 * b.task.spec.descend_s


# kwarg → what was built from it, in the file's units (read from the env, its task, its interface or its model)
BUILT: dict[str, Callable[[Any], Any]] = {
    # the PUMA
    "arm": lambda b: b.interface.robot.name.split("_")[0].replace("fz", "paper"),
    "timestep": lambda b: b.model.opt.timestep,
    "control_dt": lambda b: b.control_dt,
    "scene": lambda b: "" if f'model="fpgym_{b.robot_name}_' in b.plant.xml else None,
    "solref": lambda b: (
        b.interface._nominal["pair_solref"][0, :2].tolist()
        if "pair_solref" in b.interface._nominal
        else b.model.pair_solref[0, :2].tolist()
    ),
    "solimp": lambda b: b.model.pair_solimp[0, :3].tolist(),
    "solreffriction": lambda b: b.model.pair_solreffriction[0].tolist(),
    "impratio": lambda b: b.model.opt.impratio,
    "drive_friction": lambda b: b.plant.drive_friction,
    "w_ctrl": lambda b: b.interface.w_ctrl,
    "max_contact_force_n": lambda b: b.plant.max_contact_force_n,
    "init_qpos_noise_rad": lambda b: b.interface.init_qpos_noise_rad,
    "wrist_sensor": lambda b: b.interface.sensor is not None,
    "ft_noise_n": lambda b: b.interface.sensor.params.noise_n,
    "ft_noise_nm": lambda b: b.interface.sensor.params.noise_nm,
    "ft_bias_n": lambda b: b.interface.sensor.params.bias_n,
    "ft_bias_nm": lambda b: b.interface.sensor.params.bias_nm,
    "ft_cutoff_hz": lambda b: b.interface.sensor.params.cutoff_hz,
    # the IRB140
    "latency_steps": lambda b: b.plant.latency_steps,
    "stiffness_n_per_m": lambda b: float(_springs(b)[0]) if np.ptp(_springs(b)) == 0 else None,
    "damping_n_s_per_m": lambda b: float(b.model.dof_damping[b.interface._springs[0]]),
    # the tasks
    "path": lambda b: b.task.spec.path,
    "path_length_m": lambda b: b.task.spec.path_length_m,
    "circle_radius_m": lambda b: b.task.spec.circle_radius_m,
    "force_n": lambda b: b.task.spec.force_n,
    "friction": lambda b: b.task.spec.friction if b.model.pair_friction[0, 0] == b.task.spec.friction else None,
    "duration_s": lambda b: _insert_duration(b) if b.task.mode == "insertion" else b.task.spec.duration_s,
    "ramp_s": lambda b: b.task.spec.press_ramp_s if b.task.mode == "insertion" else b.task.spec.ramp_s,
    "contact": lambda b: b.task.spec.contact and b.model.npair > 0,
    "surface_z_m": lambda b: b.task.spec.surface_z_m,
    "surface_offset_m": _offset,
    "surface_tilt_deg": _tilt,
    "randomization": lambda b: b.interface.scheme,
    "path_center": lambda b: list(b.task.spec.path_center),
    "start_gap_m": lambda b: b.task.spec.start_gap_m,
    "approach_speed_mps": lambda b: b.task.spec.approach_speed_mps,
    "task_duration_s": lambda b: b.task.spec.task_duration_s,
    "max_time_s": lambda b: b.task.spec.max_time_s,
    "w_pos": lambda b: b.task.spec.w_pos,
    "w_force": lambda b: b.task.spec.w_force,
    "w_progress": lambda b: b.task.spec.w_progress,
    "force_scale_n": lambda b: b.task.spec.force_scale_n,
    "burr_count": lambda b: list(b.task.spec.burrs.count),
    "burr_height_m": lambda b: list(b.task.spec.burrs.height_m),
    "burr_width_m": lambda b: list(b.task.spec.burrs.width_m),
    "burr_resistance": lambda b: b.task.spec.burrs.resistance,
    "burr_preston": lambda b: b.task.spec.burrs.preston,
    "insert_depth_m": lambda b: b.task.spec.insert_depth_m,
    "hole_depth_m": lambda b: b.task.spec.hole_depth_m,
    "hole_clearance_m": lambda b: b.task.spec.clearance_m,
    "hole_offset_range_m": lambda b: b.task.spec.hole_offset_range_m,
    "hole_tilt_range_deg": lambda b: [math.degrees(a) for a in b.task.spec.hole_tilt_range_rad],
}
"""The robots' and the first three tasks' kwargs; a task or a robot added beside them brings its own as
``KWARG_BUILT`` in its test module, ``tests/<layer>/test_<name>.py`` (:func:`own_tables`)."""


def own_tables(table: str) -> dict[str, Any]:
    """The ``table`` (``"KWARG_BUILT"``, ``"KWARG_PROBES"``) of every task's and robot's own test module,
    ``tests/<layer>/test_<name>.py``, merged: where a part added after the first ones brings its kwargs' checks."""
    from conftest import part_tables

    from fpgym.interfaces import ROBOTS
    from fpgym.tasks import TASKS

    out: dict[str, Any] = {}
    for own in part_tables(table, (*ROBOTS, *TASKS)).values():
        out.update(own)
    return out


BUILT.update(own_tables("KWARG_BUILT"))


@pytest.mark.parametrize("env_id", per_id())
def test_the_spec_file_holds_every_parameter_of_its_robot_and_task(env_id: str) -> None:
    """The file names its robot and task and every kwarg they take — no more (a stray key would reach
    nothing), no fewer (a missing one would need a default in code)."""
    file = _file_kwargs(env_id)
    assert SPECS[env_id]["entry_point"] == "fpgym.env:ContactEnv"
    expected = set(known_kwargs(env_id)) - {"randomize", "render_mode", "width", "height", "camera"}
    assert set(file) == expected, (sorted(set(file) - expected), sorted(expected - set(file)))


@pytest.mark.parametrize("env_id", per_id())
def test_an_id_built_from_its_file_alone_carries_every_value_of_the_file(env_id: str) -> None:
    """``ContactEnv(**file kwargs)`` (no registry, no code default involved) — every robot and task parameter
    read back from the built env equals the file's value (the PUMA's sensor values on the same file with the
    sensor switched on)."""
    file = _file_kwargs(env_id)
    base = ContactEnv(**file)
    sensor = ContactEnv(**{**file, "wrist_sensor": True}) if file.get("wrist_sensor") is False else base
    for name, value in file.items():
        if name in ("robot", "task"):
            assert getattr(base, "robot_name" if name == "robot" else "task").__eq__(value) is not False
            continue
        env = sensor if name.startswith("ft_") else base
        built = BUILT[name](env)
        if isinstance(value, float) or (isinstance(value, list) and value and isinstance(value[0], float)):
            assert built == pytest.approx(value, rel=1e-12, abs=1e-15), (name, built, value)
        elif isinstance(value, dict):
            assert set(built) == set(value) and all(
                built[k] == v or np.allclose(built[k], v, rtol=1e-12, atol=1e-15) for k, v in value.items()
            ), (name, built, value)
        else:
            assert built == value, (name, built, value)
    assert base.task.name == file["task"] and base.robot_name == file["robot"]


@pytest.mark.parametrize("env_id", per_id())
def test_no_part_has_a_default_of_its_own(env_id: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """With the spec files out of reach, a composition given nothing is refused, naming what it needs (the
    robot's and the task's kwargs) — so the files are the only place a default is written."""
    import fpgym.env

    file = _file_kwargs(env_id)
    monkeypatch.setattr(fpgym.env, "composition_defaults", lambda robot, task: {})
    with pytest.raises(ValueError, match=r"needs '.*the defaults are in envs/\*\.toml"):
        ContactEnv(robot=file["robot"], task=file["task"])
    ContactEnv(**file)  # everything given: built


def test_a_robot_and_a_task_meet_in_one_call() -> None:
    """``make_env(robot, task, **kwargs)`` is the registered id with those kwargs; ``make_task`` builds the task
    alone; an unknown robot or task, or a kwarg neither takes, is refused in one line naming it."""
    import gymnasium as gym

    env = make_env("irb140", "deburr", force_n=2.0)
    ref = gym.make("fpgym/Irb140Deburr-v0", force_n=2.0).unwrapped
    assert env.task.spec == ref.task.spec and env.plant.xml == ref.plant.xml
    assert make_task("puma", "polish", path="circle").spec.path == "circle"
    for kwargs, message in (
        (dict(robot="kuka", task="polish"), "unknown robot 'kuka'; choose one of puma, irb140"),
        (dict(robot="puma", task="weld"), "unknown task 'weld'; choose one of polish"),
        (dict(robot="irb140", task="polish", wrist_sensor=True), "takes no kwarg 'wrist_sensor'"),
        (dict(robot="puma", task="insert", path="line"), "takes no kwarg 'path'"),
    ):
        with pytest.raises(ValueError, match=message) as err:
            make_env(**kwargs)
        assert "\n" not in str(err.value)


def test_the_robot_says_which_schedule_it_runs() -> None:
    """Timed or event is a fact of the robot interface: the same task name builds a timed task on the PUMA and an
    event task on the IRB140, each with its schedule's kwargs."""
    from fpgym.interfaces import ROBOTS
    from fpgym.tasks import TASKS

    assert {name: cls.schedule for name, cls in ROBOTS.items()} == {"puma": "timed", "irb140": "event"}
    assert make_task("puma", "polish").timed and not make_task("irb140", "polish").timed
    polish = TASKS["polish"]
    assert "duration_s" in polish.kwarg_names("timed") and "duration_s" not in polish.kwarg_names("event")
    assert "max_time_s" in polish.kwarg_names("event") and "max_time_s" not in polish.kwarg_names("timed")


@pytest.mark.parametrize("robot", ["puma", "irb140"])
def test_a_robot_file_holds_its_kwargs_once_and_an_id_only_its_changes(robot: str) -> None:
    """``envs/robots/<robot>.toml`` holds exactly the robot's kwargs (its interface's ``kwarg_names``), a ``task``
    table of kwargs every task takes on the robot's schedule, and its randomisation ranges; an id file writes a
    value of either table only to change it (never the same value again), in at most 25 lines."""
    from fpgym.interfaces import robot_class
    from fpgym.randomization import Range, robot_ranges
    from fpgym.resources import envs_dir
    from fpgym.tasks import TASKS

    with (envs_dir() / "robots" / f"{robot}.toml").open("rb") as f:
        spec = tomllib.load(f)
    assert set(spec) == {"kwargs", "task", "randomization", "kwargs-v1", "task-v1"} - (
        {"task-v1"} if robot == "irb140" else set()
    ) | {"randomization-v1"}
    assert set(spec["kwargs"]) == set(robot_class(robot).kwarg_names())
    assert set(spec["kwargs-v1"]) <= set(spec["kwargs"]) and set(spec.get("task-v1", {})) <= set(spec["task"])
    schedule = robot_class(robot).schedule
    for name, task in TASKS.items():
        assert set(spec["task"]) <= set(task.kwarg_names(schedule)), (
            name,
            set(spec["task"]) - set(task.kwarg_names(schedule)),
        )
    for scheme, table in (("v0", "randomization"), ("v1", "randomization-v1")):
        ranges = robot_ranges(robot, scheme)
        assert list(ranges) == list(spec[table]) and all(isinstance(r, Range) for r in ranges.values())
    for entry in SPECS.values():
        if entry["kwargs"]["robot"] != robot:
            continue
        newer = entry["id"].endswith("-v1")
        shared = {**spec["kwargs"], **spec["task"], **(spec["kwargs-v1"] if newer else {})}
        shared.update(spec.get("task-v1", {}) if newer else {})
        with (envs_dir() / entry["file"]).open("rb") as f:
            own = tomllib.load(f)["kwargs"]
        repeated = sorted(k for k in own if k in shared and own[k] == shared[k])
        assert not repeated, f"{entry['file']} repeats {repeated} of envs/robots/{robot}.toml"
        assert len((envs_dir() / entry["file"]).read_text().splitlines()) <= 25, entry["file"]


def test_a_robot_file_with_another_table_is_refused_naming_it(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """A misspelt table (``[tasks]``) would be dropped silently: it is refused, naming the file and the table."""
    import fpgym.resources

    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "puma.toml").write_text('[kwargs]\narm = "paper"\n[tasks]\nforce_n = 1.0\n')
    monkeypatch.setattr(fpgym.resources, "envs_dir", lambda: tmp_path)
    with pytest.raises(ValueError, match=r"robot spec puma.toml: unknown table\(s\) \['tasks'\]"):
        fpgym.resources.robot_spec("puma")


def test_a_bad_randomisation_entry_is_refused_naming_the_file(monkeypatch: pytest.MonkeyPatch) -> None:
    import fpgym.resources
    from fpgym.randomization import robot_ranges

    monkeypatch.setattr(
        fpgym.resources,
        "robot_spec",
        lambda robot: {"kwargs": {}, "randomization": {"mass_scale": {"train": [0.9, 1.1]}}},
    )
    with pytest.raises(ValueError, match=r"envs/robots/puma.toml: randomization.mass_scale is not a range"):
        robot_ranges("puma")


@pytest.mark.parametrize("robot, task", [("puma", "polish"), ("irb140", "insert")])
def test_construction_runs_one_way(robot: str, task: str) -> None:
    """The task gets everything it needs of the robot (the rig: schedule, tool radius, control period and the two
    measurement lags) when it is built; nothing is handed to it or to the robot afterwards (no ``bind``)."""
    from fpgym.interfaces import robot_class
    from fpgym.interfaces.base import RobotInterface
    from fpgym.tasks.base import Task

    assert not hasattr(Task, "bind") and not hasattr(RobotInterface, "bind")
    built = make_task(robot, task)
    env = make_env(robot, task)
    assert (built.control_dt, built.tcp_lag_s, built.force_lag_s) == (
        env.interface.control_dt,
        env.interface.tcp_lag_s,
        env.interface.force_lag_s,
    )
    assert env.interface.task is env.task and robot_class(robot).schedule == ("timed" if robot == "puma" else "event")
    if robot == "puma":  # a timed task's plan is made when it is built, at the rig's instants
        assert built.steps == round(built.spec.total_s / built.control_dt)


def test_a_robot_that_builds_another_period_than_its_rig_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """The env checks that the robot's built period and lags are the rig's the task was planned on."""
    from fpgym.interfaces.base import RobotInterface

    monkeypatch.setattr(RobotInterface, "tcp_lag_s", property(lambda self: 2e-4))
    with pytest.raises(RuntimeError, match="other than its rig's"):
        make_env("puma", "polish")


@pytest.mark.parametrize(
    "value, expected",
    [
        ((0.1, 0.2), "Uniform"),
        ({"train": (0.4, 0.6), "test": (0.6, 1.0)}, "Range"),
        ({"train": (0.4, 0.6), "test": [(0.2, 0.3), (0.7, 1.0)]}, "Range"),
        ({"train": (0.4, 0.6), "test": (0.5, 1.0)}, "overlaps the training interval"),
        ({"train": (0.6, 0.4), "test": (0.7, 1.0)}, r"x\['train'\] must be \(low, high\)"),
        ({"train": (0.4, 0.6)}, "needs exactly the keys ['test', 'train'] or ['ood-far', 'ood-near', 'train']"),
        ({"train": (0.4, 0.6), "ood-near": (0.6, 0.7), "ood-far": (0.65, 0.8)}, "overlaps the ood-near interval"),
        ({"train": (0.4, 0.6), "ood-near": (0.5, 0.7), "ood-far": (0.7, 0.8)}, "overlaps the training interval"),
        ((0.0, 0.2), "must be (low, high) with 0 < low"),
    ],
)
def test_one_parser_reads_every_drawn_range(value: Any, expected: str) -> None:
    """``fpgym.randomization.parse_draw`` is what a task's drawn kwarg (surface offset, true radius) and a robot
    file's range go through: a pair is drawn at every level, a table per level; bad ones are refused naming them."""
    from fpgym.randomization import parse_draw

    if expected in ("Uniform", "Range"):
        drawn = parse_draw("x", value, nominal=0.5, positive=True)
        assert type(drawn).__name__ == expected
        if expected == "Range":
            assert drawn.draw("none", np.random.default_rng(0)) == 0.5
    else:
        with pytest.raises(
            ValueError,
            match=expected if "\\" in expected else re.escape(expected),
        ):
            parse_draw("x", value, nominal=0.5, positive=True)
