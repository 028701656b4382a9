"""Registers every env spec found in ``envs/`` with Gymnasium (a new variant is a new TOML file)."""

from __future__ import annotations

import re
import warnings
from typing import Any

import gymnasium as gym

from fpgym.resources import load_specs

RENDER_KWARGS = ("render_mode", "width", "height", "camera")
"""The env kwargs that change only how it is drawn (never its observation, dynamics, reward or success)."""
_VERSIONED = re.compile(r"^(?P<name>.+)-v(?P<version>\d+)$")


OUT_OF_DATE = r"(?s).*The environment fpgym/\S+ is out of date"
"""Gymnasium's warning on ``gym.make`` of an id with a newer version registered, for fpgym's ids: not issued. An
older fpgym version is kept, not deprecated: ``-v0`` is the papers' reproduction and the ids' first release, ``-v1``
the benchmark's levels (docs/versioning.md, "Which version")."""


def register_all() -> list[str]:
    """Registers all specs (idempotent) and returns their ids; Gymnasium's out-of-date warning is not issued for
    them (:data:`OUT_OF_DATE`)."""
    warnings.filterwarnings("ignore", message=OUT_OF_DATE, category=DeprecationWarning)
    ids = []
    for spec in load_specs():
        if spec["id"] not in gym.registry:
            gym.register(id=spec["id"], entry_point=spec["entry_point"], kwargs=dict(spec["kwargs"]))
        ids.append(spec["id"])
    return ids


def registered_ids(version: int | None = None) -> list[str]:
    """Ids of the fpgym envs (all specs in ``envs/``); with ``version``, those of that version only
    (``registered_ids(1)``: the ``-v1`` ids)."""
    ids = [spec["id"] for spec in load_specs()]
    return ids if version is None else [i for i in ids if split_version(i)[1] == version]


def latest_ids() -> list[str]:
    """The newest registered version of every env name (the ids new work should use: docs/versioning.md)."""
    newest: dict[str, tuple[int, str]] = {}
    for env_id in registered_ids():
        name, version = split_version(env_id)
        if version >= newest.get(name, (-1, ""))[0]:
            newest[name] = (version, env_id)
    return sorted(v for _, v in newest.values())


def expand_ids(items: list[str]) -> list[str]:
    """Command-line env ids with the shortcuts ``all`` (every registered id), ``latest`` (:func:`latest_ids`) and
    ``v0``, ``v1``, ... (every id of that version); other items are kept as given (checked by the caller)."""
    out: list[str] = []
    for item in items:
        if item == "all":
            found = registered_ids()
        elif item == "latest":
            found = latest_ids()
        elif item[:1] == "v" and item[1:].isdigit():
            found = registered_ids(int(item[1:]))
        else:
            found = [item]
        out += [i for i in found if i not in out]
    return out


def levels_of(env_id: str, env_kwargs: dict[str, Any] | None = None) -> tuple[str, ...]:
    """The randomisation levels an id takes (with ``env_kwargs``' ``randomization``, if given): its scheme's,
    :data:`fpgym.randomization.SCHEMES`."""
    from fpgym.randomization import SCHEMES, check_scheme

    return SCHEMES[check_scheme(_scheme(env_id, env_kwargs))]


def headline_level(env_id: str, env_kwargs: dict[str, Any] | None = None) -> str:
    """The level an id's headline figures are measured at (:data:`fpgym.randomization.HEADLINE`): ``test`` on the
    ``-v0`` ids, ``train`` (new seeds of the training distribution) on the ``-v1`` ids."""
    from fpgym.randomization import HEADLINE, check_scheme

    return HEADLINE[check_scheme(_scheme(env_id, env_kwargs))]


def _scheme(env_id: str, env_kwargs: dict[str, Any] | None) -> str:
    given = (env_kwargs or {}).get("randomization")
    if given is not None:
        return str(given)
    spec = next((s for s in load_specs() if s["id"] == env_id), None)
    if spec is None:
        check_env_id(env_id)
    return str(spec["kwargs"].get("randomization", "v0")) if spec else "v0"


ENV_KWARGS = ("randomize", *RENDER_KWARGS)
"""The env's own kwargs (beside ``robot``, ``task`` and theirs; :class:`fpgym.env.ContactEnv`)."""


def composition_defaults(robot: str, task: str) -> dict[str, object]:
    """The kwargs of the spec file (``envs/*.toml``) that composes ``robot`` with ``task`` (without ``robot`` and
    ``task``), or ``{}`` when none does — the one place a default is written. Of several versions, the oldest's
    (``-v0``: a ``ContactEnv(robot=..., task=...)`` built without an id keeps its behaviour when a version is
    added)."""
    for spec in load_specs():
        kwargs = spec["kwargs"]
        if kwargs.get("robot") == robot and kwargs.get("task") == task:
            return {k: v for k, v in kwargs.items() if k not in ("robot", "task")}
    return {}


def split_version(env_id: str) -> tuple[str, int]:
    """An id's name and version: ``"fpgym/PumaInsert-v0"`` → ``("fpgym/PumaInsert", 0)``.

    Raises:
        ValueError: the id does not end in ``-vN``.
    """
    match = _VERSIONED.match(str(env_id))
    if match is None:
        raise ValueError(f"env id {env_id!r} does not end in a version -vN")
    return match["name"], int(match["version"])


def env_version(env_id: str) -> int:
    """An id's version, the ``N`` of its ``-vN`` (bumped on any change to its dynamics, reward, observation or
    success rule: docs/versioning.md)."""
    return split_version(env_id)[1]


def current_id(env_id: str) -> str | None:
    """The registered fpgym id of the same name as ``env_id``: ``env_id`` itself when it is registered, else the
    newest registered version of its name, or ``None``: no version of it is registered."""
    ids = registered_ids()
    if env_id in ids:
        return env_id
    name = split_version(env_id)[0]
    return next((other for other in latest_ids() if split_version(other)[0] == name), None)


def composition_id(robot: str, task: str) -> str | None:
    """The registered id whose spec file composes ``robot`` with ``task`` (``None``: none does); of several versions,
    the oldest (as :func:`composition_defaults`)."""
    for spec in load_specs():
        kwargs = spec["kwargs"]
        if kwargs.get("robot") == robot and kwargs.get("task") == task:
            return str(spec["id"])
    return None


def plain(value: Any) -> Any:
    """A kwarg's value as plain JSON data: tuples as lists, paths as strings, NumPy scalars as Python numbers (so
    that a spec file's, a caller's and a record's spelling compare equal)."""
    import os

    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", None) == ():
        return value.item()
    return value


def check_env_id(env_id: str, offer_all: bool = False) -> None:
    """Refuses an id that is not an fpgym id in one line, with the closest id (``did you mean``) and every id.

    Args:
        env_id: the id.
        offer_all: the message also offers the shortcuts of :func:`expand_ids` (a script that takes them, and
            expands them itself).

    Raises:
        ValueError: not a registered fpgym id.
    """
    from fpgym.validation import unknown_choice

    ids = registered_ids()
    if env_id not in ids:
        raise ValueError(unknown_choice("env", env_id, ids, ", all, latest or v0, v1" if offer_all else ""))


def _composition(env_id: str) -> tuple[str, str]:
    check_env_id(env_id)
    kwargs = gym.spec(env_id).kwargs
    return str(kwargs["robot"]), str(kwargs["task"])


def known_kwargs(env_id: str) -> list[str]:
    """The kwargs ``gym.make(env_id, ...)`` takes: ``robot``, ``task``, the env's own, its robot's and its
    task's (for the robot's schedule).

    Raises:
        ValueError: ``env_id`` is not an fpgym id.
    """
    from fpgym.interfaces import robot_class
    from fpgym.tasks import task_class

    robot, task = _composition(env_id)
    robot_cls = robot_class(robot)
    return ["robot", "task", *ENV_KWARGS, *robot_cls.kwarg_names(), *task_class(task).kwarg_names(robot_cls.schedule)]


def interface_kind(env_id: str) -> str:
    """The robot interface kind of an id (``"drives"``, ``"link"``): what a policy must speak."""
    from fpgym.interfaces import robot_class

    return str(robot_class(_composition(env_id)[0]).kind)


def task_name(env_id: str) -> str:
    """The task of an id (``"polish"``, ...)."""
    return _composition(env_id)[1]


def check_kwargs(env_id: str, kwargs: dict[str, object]) -> None:
    """Refuses, in one line naming them, kwargs that ``env_id``'s env does not take (before anything is built).

    Raises:
        ValueError: an unknown id; an unknown kwarg (:class:`~fpgym.validation.UnknownKwargError`, also a
            ``TypeError``).
    """
    from fpgym.validation import UnknownKwargError, unknown_names

    known = known_kwargs(env_id)
    unknown = sorted(set(kwargs) - set(known))
    if unknown:
        raise UnknownKwargError(f"{env_id} takes no kwarg {unknown_names(unknown, known)}; it takes {', '.join(known)}")


def command_line_kwargs(items: list[str], env_ids: list[str], level_flag: str | None = None) -> dict[str, object]:
    """The env kwargs of a script's ``--set KEY=VALUE`` items (:func:`fpgym.validation.parse_kwargs`), checked
    against every id they are for (:func:`check_kwargs`).

    Args:
        items: the ``--set`` items.
        env_ids: the ids the kwargs go to (each must be an fpgym id).
        level_flag: the script's own option for the randomisation level (e.g. ``"--randomize"``): ``randomize``
            is then refused in ``--set``; ``None`` accepts it.

    Raises:
        ValueError: a malformed item, ``randomize`` where the script has its own flag, or a kwarg an id does not
            take; the message is one line.
    """
    from fpgym.validation import parse_kwargs

    kwargs = parse_kwargs(items)
    if level_flag is not None and "randomize" in kwargs:
        raise ValueError(f"give the randomisation level with {level_flag}, not --set")
    for env_id in env_ids:
        check_kwargs(env_id, kwargs)
    return kwargs
