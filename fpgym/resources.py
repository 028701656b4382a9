"""Where the env specs (``envs/*.toml``), the robots' spec files (``envs/robots/*.toml``) and the scene templates
(``envs/scenes/*.xml``) are, and how an id's spec is read: its robot's kwargs first, then the id file's own.

In a wheel the top-level ``envs/`` folder is shipped as the data package ``fpgym/_envs``; in a source checkout
(e.g. running the tests without installing) the folder next to the package is used.
"""

from __future__ import annotations

import os
import sys
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


@lru_cache(maxsize=1)
def envs_dir() -> Path:
    """The folder holding the env specs."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "_envs", here.parent / "envs"):
        if candidate.is_dir() and any(candidate.glob("*.toml")):
            return candidate
    raise FileNotFoundError(f"fpgym env specs not found next to {here} (is the installation complete?)")


def scene_template(name: str | os.PathLike[str]) -> str:
    """Text of a scene template: a name (a string) is a file of ``envs/scenes`` — never a path: a name with a folder
    in it, ``..`` or an absolute path is refused, so a scene named in a spec file, a run's record or on the command
    line reads nothing else; a path object (``pathlib.Path``, passed from Python) is your own template file (an
    ``.xml`` with the same placeholders).

    Raises:
        ValueError: naming ``scene``: an unknown name, a path given as a string, or a path object that is not an
            existing ``.xml`` file.
    """
    scenes = envs_dir() / "scenes"
    available = sorted(p.name for p in scenes.glob("*.xml"))
    if isinstance(name, os.PathLike):
        own = Path(name).expanduser()
        if own.suffix != ".xml" or not own.is_file():
            raise ValueError(f"scene {str(own)!r} is not an .xml file")
        return own.read_text(encoding="utf-8")
    if not isinstance(name, str):
        raise ValueError(f"scene must be a name in envs/scenes or a pathlib.Path, got {name!r}")
    if Path(name).name != name or name in ("", ".", ".."):
        raise ValueError(
            f"scene {name!r} is a path: a string names a file of envs/scenes ({available}); pass your "
            "own template as a pathlib.Path"
        )
    path = scenes / name
    if not path.is_file():
        raise ValueError(f"unknown scene {name!r}; available: {available}, or your own template as a pathlib.Path")
    return _shipped_template(path)


@cache
def _shipped_template(path: Path) -> str:
    return path.read_text(encoding="utf-8")


_ROBOT_TABLES = ("kwargs", "task", "randomization", "kwargs-v1", "task-v1", "randomization-v1")
"""A robot file's tables: what every id of the robot starts from (``kwargs``, ``task``) and the ``-v0`` ids' ranges
(``randomization``); what the ``-v1`` ids change of them (``kwargs-v1``, ``task-v1``) and their ranges
(``randomization-v1``, :func:`fpgym.randomization.robot_ranges`)."""


def robot_spec(robot: str) -> dict[str, Any]:
    """A robot's spec file, ``envs/robots/<robot>.toml``: its ``kwargs`` (every id of the robot starts from them),
    its ``task`` table (the working point of its paper's experiment: the task kwargs every task of the robot starts
    from) and its ``randomization`` ranges (:mod:`fpgym.randomization`), then what the ``-v1`` ids change
    (``kwargs-v1``, ``task-v1``) and their ranges (``randomization-v1``). A robot without a file: empty tables.

    Raises:
        ValueError: a file that is not a robot spec (a table missing or of another type).
    """
    path = envs_dir() / "robots" / f"{robot}.toml"
    if not path.is_file():
        return {key: {} for key in _ROBOT_TABLES}
    spec = _robot_spec(path)
    return {key: dict(spec[key]) for key in _ROBOT_TABLES}


@cache
def _robot_spec(path: Path) -> dict[str, Any]:
    with path.open("rb") as f:
        spec = tomllib.load(f)
    for key in _ROBOT_TABLES:
        if not isinstance(spec.get(key, {}), dict):
            raise ValueError(f"robot spec {path.name}: {key!r} must be a table")
    unknown = sorted(set(spec) - set(_ROBOT_TABLES))
    if unknown:
        raise ValueError(f"robot spec {path.name}: unknown table(s) {unknown}; a robot file has {list(_ROBOT_TABLES)}")
    return {key: spec.get(key, {}) for key in _ROBOT_TABLES}


def _version(env_id: str) -> int:
    """The ``N`` of an id's ``-vN`` (0 for an id without one: the registration refuses it)."""
    head, _, tail = env_id.rpartition("-v")
    return int(tail) if head and tail.isdigit() else 0


def load_specs() -> list[dict[str, Any]]:
    """All env specs, sorted by id. Each is the parsed TOML with at least ``id``, ``entry_point``, ``kwargs``; its
    ``kwargs`` are its robot's (:func:`robot_spec`, the id's ``robot``: the ``kwargs`` table, then the ``task``
    table; for an id of version 1 or later the ``kwargs-v1`` and ``task-v1`` tables over them) updated with the id
    file's own — a value shared by a robot's ids is written once, in its file, and an id writes only its task's
    values and what it changes."""
    specs = []
    for path in sorted(envs_dir().glob("*.toml")):
        with path.open("rb") as f:
            spec = tomllib.load(f)
        for key in ("id", "entry_point", "kwargs"):
            if key not in spec:
                raise ValueError(f"env spec {path.name} lacks {key!r}")
        robot = spec["kwargs"].get("robot")
        if isinstance(robot, str):
            own = spec["kwargs"]
            base = robot_spec(robot)
            newer = _version(str(spec["id"])) >= 1
            spec["kwargs"] = {
                "robot": robot,
                "task": own.get("task"),
                **base["kwargs"],
                **base["task"],
                **(base["kwargs-v1"] if newer else {}),
                **(base["task-v1"] if newer else {}),
                **{k: v for k, v in own.items() if k not in ("robot", "task")},
            }
            if spec["kwargs"]["task"] is None:
                del spec["kwargs"]["task"]
        spec["file"] = path.name
        specs.append(spec)
    return sorted(specs, key=lambda s: s["id"])
