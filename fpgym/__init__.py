"""fpgym: Gymnasium environments of robot contact tasks with classical force/position expert policies.

``import fpgym`` registers every env spec in ``envs/`` (e.g. ``fpgym/PumaPolish-v0``). It imports neither torch
nor rerun, nor (until they are used) MuJoCo and Pinocchio.
"""

from __future__ import annotations

from typing import Any

from fpgym.registration import register_all, registered_ids
from fpgym.retired import RETIRED, install, message

install()  # a retired module path fails naming its new home (fpgym.retired)

__version__ = "0.1.0"
__all__ = ["ENV_IDS", "make_baseline", "make_env", "make_expert", "registered_ids", "__version__"]

ENV_IDS: list[str] = register_all()
"""Ids of every registered fpgym env."""


def make_env(robot: str, task: str, **kwargs: Any) -> Any:
    """Any robot with any task: ``fpgym.env.ContactEnv(robot=robot, task=task, **kwargs)`` (kwargs not given from
    that composition's spec file in ``envs/``; see :func:`fpgym.env.make_env`)."""
    from fpgym.env import make_env as _make_env

    return _make_env(robot, task, **kwargs)


def make_baseline(env: Any, name: str = "pd") -> Any:
    """A baseline policy ``obs → action`` for ``env`` (see :func:`fpgym.experts.make_baseline`)."""
    from fpgym.experts import make_baseline as _make_baseline

    return _make_baseline(env, name)


SUBMODULES = (
    "robots",
    "controllers",
    "plant",
    "tasks",
    "interfaces",
    "residual",
    "experts",
    "policies",
    "wrappers",
    "eval",
    "learn",
    "tools",
)
"""What ``fpgym.<name>`` imports on first use, from the bottom layer up."""


def __getattr__(name: str) -> Any:
    """``fpgym.wrappers`` (and the other modules of :data:`SUBMODULES`) on first use, so that ``import fpgym``
    stays light (no MuJoCo, Pinocchio, torch or rerun until an env, expert or wrapper is used); a retired module
    is an ``AttributeError`` naming its new home (:mod:`fpgym.retired`)."""
    if name in SUBMODULES:
        import importlib

        return importlib.import_module(f"fpgym.{name}")
    if f"fpgym.{name}" in RETIRED:
        raise AttributeError(message(f"fpgym.{name}"))
    raise AttributeError(f"module 'fpgym' has no attribute {name!r}")


def make_expert(env: Any, variant: str = "ours", **options: Any) -> Any:
    """The env's expert policy ``obs → action`` (see :func:`fpgym.experts.make_expert`): for the PUMA envs the
    torque-split controller of Filaretov & Zuev (2013), ``variant`` ``"ours"`` (default), ``"lq"`` or ``"paper"``."""
    from fpgym.experts import make_expert as _make_expert

    return _make_expert(env, variant, **options)
