"""Registers every env spec found in ``envs/`` with Gymnasium (a new variant is a new TOML file)."""

from __future__ import annotations

import gymnasium as gym

from fpgym.resources import load_specs


def register_all() -> list[str]:
    """Registers all specs (idempotent) and returns their ids."""
    ids = []
    for spec in load_specs():
        if spec["id"] not in gym.registry:
            gym.register(id=spec["id"], entry_point=spec["entry_point"], kwargs=dict(spec["kwargs"]))
        ids.append(spec["id"])
    return ids


def registered_ids() -> list[str]:
    """Ids of the fpgym envs (all specs in ``envs/``)."""
    return [spec["id"] for spec in load_specs()]


ENV_KWARGS = ("randomize", "render_mode", "width", "height", "camera")
"""The env's own kwargs (beside ``robot``, ``task`` and theirs; :class:`fpgym.env.ContactEnv`)."""


def composition_defaults(robot: str, task: str) -> dict[str, object]:
    """The kwargs of the spec file (``envs/*.toml``) that composes ``robot`` with ``task`` (without ``robot`` and
    ``task``), or ``{}`` when none does — the one place a default is written."""
    for spec in load_specs():
        kwargs = spec["kwargs"]
        if kwargs.get("robot") == robot and kwargs.get("task") == task:
            return {k: v for k, v in kwargs.items() if k not in ("robot", "task")}
    return {}


def check_env_id(env_id: str, offer_all: bool = False) -> None:
    """Refuses an id that is not an fpgym id in one line, with the closest id (``did you mean``) and every id.

    Args:
        env_id: the id.
        offer_all: the message also offers ``all`` (a script that takes it for every id, and expands it itself).

    Raises:
        ValueError: not a registered fpgym id.
    """
    from fpgym.validation import unknown_choice

    ids = registered_ids()
    if env_id not in ids:
        raise ValueError(unknown_choice("env", env_id, ids, " or all" if offer_all else ""))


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
