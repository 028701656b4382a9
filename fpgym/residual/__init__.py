"""The residual: a learned correction on top of a classical controller, in a space the controller offers
(docs/residual.md).

* :mod:`fpgym.residual.defaults` — the one table of the residual's and its training's defaults;
* :mod:`fpgym.residual.space` — the residual spaces (:class:`ResidualSpace`) the experts offer;
* :mod:`fpgym.residual.corrector` — an expert that can be corrected (:class:`Correctable`) and a residual applied
  to it (:class:`Corrector`);
* :mod:`fpgym.residual.observation` — the policy observation (the env's, the expert's signals, task-frame errors,
  history) and the policies acting on it on the bare env (:class:`ExpertCorrected`, :class:`ExpertObserved`);
* :mod:`fpgym.residual.reward` — the residual reward;
* :mod:`fpgym.residual.wrapper` — the Gymnasium wrapper a residual policy trains in (:class:`Residual`, also
  ``fpgym.wrappers.Residual``).

What a residual sees of the task-frame error is the robot interface's (``interface.residual_features()``). The
names below are imported when first used: the spaces, the corrector, the observation and the reward sit below the
experts (which offer the spaces), the wrapper above them (it builds an expert by name).
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "AUTHORITY": "defaults",
    "TRAINING": "defaults",
    "WRAPPER": "defaults",
    "REWARD": "defaults",
    "LEARNER": "defaults",
    "ACTION": "space",
    "ResidualSpace": "space",
    "action_space": "space",
    "PUMA_ACTION_SPACE": "space",
    "SURFACE_SPACE": "space",
    "INSERT_SPACE": "space",
    "IRB140_ACTION_SPACE": "space",
    "Correctable": "corrector",
    "Corrector": "corrector",
    "additive_act": "corrector",
    "PolicyObservation": "observation",
    "ExpertCorrected": "observation",
    "ExpertObserved": "observation",
    "ResidualReward": "reward",
    "REWARD_TERMS": "reward",
    "Residual": "wrapper",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
