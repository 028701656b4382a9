"""Applying a residual: an expert that offers corrections (:class:`Correctable`) and one of its residual spaces at
an authority (:class:`Corrector`), turning a residual ``a ∈ [-1, 1]ⁿ`` into the expert's corrected action.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fpgym.residual.defaults import AUTHORITY
from fpgym.residual.space import ACTION, ResidualSpace, action_space


def additive_act(policy: Any, obs: np.ndarray, correction: np.ndarray) -> np.ndarray:
    """``clip(policy(obs) + correction, −1, 1)`` — an additive space's action."""
    return np.minimum(np.maximum(policy(obs) + correction, -1.0), 1.0)  # np.clip, without its overhead


class Correctable:
    """What an expert that a residual policy may correct offers: its residual spaces (the first is its default)
    and its action with a correction applied."""

    residual_spaces: tuple[ResidualSpace, ...] = ()

    def residual_space(self, name: str | None = None) -> ResidualSpace:
        """The residual space called ``name`` (``None``: the default).

        Raises:
            ValueError: a space this expert does not offer (naming those it does).
        """
        spaces_ = self.residual_spaces
        if name is None:
            return spaces_[0]
        for space in spaces_:
            if space.name == name:
                return space
        raise ValueError(
            f"{type(self).__name__} offers no residual space {name!r}; it offers {[s.name for s in spaces_]}"
        )

    def act(self, obs: np.ndarray, correction: np.ndarray, space: ResidualSpace) -> np.ndarray:
        """The action with ``correction`` (``space``'s units) applied; an all-zero correction gives
        ``self(obs)`` bit for bit."""
        return additive_act(self, obs, correction)


class Corrector:
    """An expert and one of its residual spaces at an authority: a residual ``a ∈ [-1, 1]ⁿ`` becomes the correction
    ``scale · a · units`` and the expert's action with it applied (``"action"`` spaces: ``clip(expert(obs) +
    scale·a, −1, 1)``). What :class:`fpgym.residual.wrapper.Residual` applies at every inner step, and
    :class:`fpgym.residual.observation.ExpertCorrected` for a policy acting on the env's own action.

    Args:
        expert: ``obs → action`` (a :class:`Correctable` offers its spaces; a plain callable only ``"action"``, at
            the authority of :data:`fpgym.residual.defaults.AUTHORITY` ``"callable.action"``).
        space: the residual space's name (``None``: the expert's default).
        scale: the authority in the space's units (``None``: its ``default_scale``; at most its ``max_scale``).
        n_action: the env's action size.

    Raises:
        ValueError: a space the expert does not offer, a scale outside [0, max_scale], an additive space of
            another size than the action.
    """

    def __init__(self, expert: Any, space: str | None, scale: float | None, n_action: int) -> None:
        import numbers

        if hasattr(expert, "residual_space"):
            rspace = expert.residual_space(space)
        elif space not in (None, ACTION):
            raise ValueError(
                f"{type(expert).__name__} offers no residual space {space!r}; a plain callable offers only {ACTION!r}"
            )
        else:
            rspace = action_space(n_action, *AUTHORITY["callable.action"])
        scale = rspace.default_scale if scale is None else scale
        if isinstance(scale, bool) or not (isinstance(scale, numbers.Real) and 0 <= scale <= rspace.max_scale):
            raise ValueError(
                f"scale must be in [0, {rspace.max_scale:g}] for the {rspace.name!r} residual space, got {scale!r}"
            )
        if rspace.additive and rspace.size != n_action:
            raise ValueError(
                f"the additive residual space {rspace.name!r} has {rspace.size} dimensions, the env's action {n_action}"
            )
        self.expert = expert
        self.space = rspace
        self.scale = float(scale)
        self._units = None if rspace.additive else np.asarray(rspace.units, dtype=float)
        self._act = expert.act if hasattr(expert, "act") else self._plain_act

    def correction(self, a: np.ndarray) -> np.ndarray:
        """The correction of a residual already clipped to [-1, 1] (float32, as the expert's action)."""
        return self.scale * a if self._units is None else self.scale * self._units * a

    def act(self, obs: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """The expert's action on ``obs`` with ``correction`` applied (zero: ``expert(obs)`` bit for bit)."""
        return self._act(obs, correction, self.space)

    def _plain_act(self, obs: np.ndarray, correction: np.ndarray, space: Any) -> np.ndarray:
        return additive_act(self.expert, obs, correction)
