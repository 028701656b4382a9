"""What every expert checks of its env: an fpgym env, with the robot interface the expert speaks."""

from __future__ import annotations

import gymnasium as gym

from fpgym.env import ContactEnv


def env_with(env: gym.Env, kind: str) -> ContactEnv:
    """The unwrapped fpgym env, checked to have the robot interface ``kind`` (``"drives"`` or ``"link"``).

    Raises:
        TypeError: another env, or another interface.
    """
    base = env.unwrapped
    if not isinstance(base, ContactEnv) or base.interface.kind != kind:
        what = "the PUMA's voltage interface (drives)" if kind == "drives" else "the IRB140's joint-target link"
        raise TypeError(f"this policy needs {what}, got {type(base).__name__}")
    return base


def interface_kind(env: gym.Env) -> str:
    """The ``kind`` of an fpgym env's robot interface (``"drives"``, ``"link"``).

    Raises:
        TypeError: not an fpgym env.
    """
    base = env.unwrapped
    if not isinstance(base, ContactEnv):
        raise TypeError(f"expected an fpgym env, got {type(base).__name__}")
    return base.interface.kind
