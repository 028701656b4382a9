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


def known_kwargs(env_id: str) -> list[str]:
    """The kwargs ``gym.make(env_id, ...)`` takes: the env class's constructor arguments (from its entry point).

    Raises:
        ValueError: ``env_id`` is not an fpgym id.
    """
    import inspect

    if env_id not in registered_ids():
        raise ValueError(f"unknown env {env_id!r}; choose one of {', '.join(registered_ids())}")
    entry = gym.spec(env_id).entry_point
    cls = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
    params = inspect.signature(cls.__init__).parameters
    return [name for name, p in params.items() if name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD]


def check_kwargs(env_id: str, kwargs: dict[str, object]) -> None:
    """Refuses, in one line naming them, kwargs that ``env_id``'s env does not take (before anything is built).

    Raises:
        ValueError: an unknown id or kwarg.
    """
    known = known_kwargs(env_id)
    unknown = sorted(set(kwargs) - set(known))
    if unknown:
        raise ValueError(f"{env_id} takes no kwarg {', '.join(map(repr, unknown))}; it takes {', '.join(known)}")
