"""The experts by robot: :func:`make_expert` builds an env's expert from its robot interface."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from fpgym.experts.common import interface_kind
from fpgym.experts.insertion import JamAwarePolicy
from fpgym.experts.position_force import (
    IRB140_OPTIONS,
    IRB140_VARIANTS,
    PositionForcePolicy,
)
from fpgym.experts.torque_split import EXPERT_VARIANTS, PUMA_OPTIONS, TorqueSplitPolicy
from fpgym.validation import UnknownKwargError, unknown_names

JAM_OPTIONS = frozenset({"jam_aware", "jam"})
"""The IRB140 expert's insertion options: ``jam_aware=True`` wraps it in the jam supervisor
(:class:`~fpgym.experts.insertion.JamAwarePolicy`; the ``jam-aware`` policy), ``jam`` its settings
(:class:`~fpgym.controllers.insertion.JamConfig`)."""


@dataclass(frozen=True)
class ExpertEntry:
    """An interface kind's expert: its policy class (built as ``policy(env, variant, **options)``), the robot's name
    in messages, its variants (the first the default) and its options."""

    policy: Callable[..., Any]
    robot: str
    variants: tuple[str, ...]
    options: frozenset[str]


EXPERTS_BY_KIND: dict[str, ExpertEntry] = {
    "drives": ExpertEntry(TorqueSplitPolicy, "PUMA", EXPERT_VARIANTS, frozenset(PUMA_OPTIONS)),
    "link": ExpertEntry(
        lambda env, variant, jam_aware=False, jam=None, **options: (
            JamAwarePolicy(env, jam, **options) if jam_aware else PositionForcePolicy(env, **options)
        ),
        "IRB140",
        IRB140_VARIANTS,
        frozenset(IRB140_OPTIONS | JAM_OPTIONS),
    ),
}
"""The expert of each robot interface kind (a robot of a new kind adds its row here)."""


def make_expert(env: gym.Env, variant: str = "ours", **options: Any) -> Any:
    """The expert policy of an fpgym env, by its robot interface's kind (:data:`EXPERTS_BY_KIND`): for the PUMA envs
    the torque-split controller (:class:`~fpgym.experts.torque_split.TorqueSplitPolicy`: ``variant`` = ``"ours"``
    — the default, the only one that regulates force in rigid contact —, ``"lq"`` or ``"paper"``;
    ``force_feedback="wrist"``; ``privileged=True``); for the IRB140 envs the thesis' position-based force
    controller (:class:`~fpgym.experts.position_force.PositionForcePolicy`: one variant, ``"ours"``;
    ``adaptive_stiffness=True``; ``gain_schedule=True``; ``privileged=True``; on the insertion ``jam_aware=True``,
    with ``jam`` its settings).

    Raises:
        ValueError: a variant the robot's expert does not have, or a bad value of an option (named, with the
            closest known one and all of them).
        UnknownKwargError: an option it does not have (a ``TypeError`` too, as Python's for a keyword argument).
    """
    entry = EXPERTS_BY_KIND[interface_kind(env)]
    if variant not in entry.variants:
        raise ValueError(
            f"the {entry.robot} expert has no variant {unknown_names([variant], entry.variants)}; its "
            f"variants: {', '.join(entry.variants)}"
        )
    unknown = sorted(set(options) - entry.options)
    if unknown:
        raise UnknownKwargError(
            f"the {entry.robot} expert has no option {unknown_names(unknown, entry.options)}; its "
            f"options: {', '.join(sorted(entry.options))}"
        )
    return entry.policy(env, variant, **options)
