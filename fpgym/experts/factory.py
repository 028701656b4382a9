"""The experts by robot: :func:`make_expert` builds an env's expert from its robot interface."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from fpgym.experts.common import interface_kind
from fpgym.experts.position_force import (
    IRB140_OPTIONS,
    IRB140_VARIANTS,
    PositionForcePolicy,
)
from fpgym.experts.torque_split import EXPERT_VARIANTS, PUMA_OPTIONS, TorqueSplitPolicy
from fpgym.validation import UnknownKwargError, unknown_names


def make_expert(env: gym.Env, variant: str = "ours", **options: Any) -> Any:
    """The expert policy of an fpgym env: for the PUMA envs the torque-split controller (:class:`TorqueSplitPolicy`:
    ``variant`` = ``"ours"`` — the default, the only one that regulates force in rigid contact —, ``"lq"`` or
    ``"paper"``; ``force_feedback="wrist"``; ``privileged=True``); for the IRB140 envs the thesis' position-based
    force controller (:class:`PositionForcePolicy`: one variant, ``"ours"``; ``gain_schedule=True``;
    ``privileged=True``).

    Raises:
        ValueError: a variant the robot's expert does not have, or a bad value of an option (named, with the
            closest known one and all of them).
        UnknownKwargError: an option it does not have (a ``TypeError`` too, as Python's for a keyword argument).
    """
    link = interface_kind(env) == "link"
    robot, variants = ("IRB140", IRB140_VARIANTS) if link else ("PUMA", EXPERT_VARIANTS)
    if variant not in variants:
        raise ValueError(f"the {robot} expert has no variant {unknown_names([variant], variants)}; its variants: "
                         f"{', '.join(variants)}")
    known = IRB140_OPTIONS if link else PUMA_OPTIONS
    unknown = sorted(set(options) - known)
    if unknown:
        raise UnknownKwargError(f"the {robot} expert has no option {unknown_names(unknown, known)}; its options: "
                                f"{', '.join(sorted(known))}")
    if link:
        return PositionForcePolicy(env, **options)
    return TorqueSplitPolicy(env, variant, **options)
