"""The experts: each paper's controller (:mod:`fpgym.controllers`, the law) wrapped as a policy ``obs → action``
on its robot's interface, and the baselines that are no paper's (docs/glossary.md, "Controller, expert, baseline").

* :mod:`fpgym.experts.torque_split` — the PUMA's expert (:class:`TorqueSplitPolicy`, Filaretov & Zuev 2013);
* :mod:`fpgym.experts.observer` and :mod:`fpgym.experts.calibration` — its force loop on a generalized-momentum
  observer with the joint friction identified per episode by a free-space excitation (the ``observer`` baseline);
* :mod:`fpgym.experts.position_force` — the IRB140's expert (:class:`PositionForcePolicy`, the thesis) and its
  stiffness estimate;
* :mod:`fpgym.experts.insertion` — the IRB140 expert under a jam supervisor
  (:class:`~fpgym.experts.insertion.JamAwarePolicy`, the ``jam-aware`` policy; :mod:`fpgym.controllers.insertion`);
* :mod:`fpgym.experts.baselines` — the PUMA's impedance controller (``"pd"``) and the zero action;
* :mod:`fpgym.experts.factory` — :func:`make_expert`, an env's expert by its robot interface.

A policy reads the observation, the env's public step index (to know when an episode starts) and the frozen
:attr:`fpgym.env.ContactEnv.description` it takes once per episode — the task's planned geometry and targets and
the robot's nominal parameters — never the ground truth (contact forces, the surface's real height, the hole's
real pose) nor env privates (the privileged variants, references and never baselines, excepted). What a residual
policy may correct of an expert is :mod:`fpgym.residual`'s.
"""

from __future__ import annotations

from typing import Any

from fpgym.experts.baselines import ImpedancePolicy, ZeroPolicy, make_baseline
from fpgym.experts.factory import make_expert
from fpgym.experts.position_force import (
    GAIN_DESIGN_STIFFNESS_N_PER_M,
    IRB140_VARIANTS,
    PositionForcePolicy,
    StiffnessEstimator,
)
from fpgym.experts.torque_split import (
    EXPERT_VARIANTS,
    FORCE_FEEDBACK,
    WRIST_FORCE_LOOP,
    WRIST_INTEGRAL_LOOP,
    TorqueSplitPolicy,
    true_robot,
)

__all__ = [
    "EXPERT_VARIANTS",
    "FORCE_FEEDBACK",
    "GAIN_DESIGN_STIFFNESS_N_PER_M",
    "IRB140_VARIANTS",
    "WRIST_FORCE_LOOP",
    "WRIST_INTEGRAL_LOOP",
    "ImpedancePolicy",
    "PositionForcePolicy",
    "StiffnessEstimator",
    "TorqueSplitPolicy",
    "ZeroPolicy",
    "make_baseline",
    "make_expert",
    "true_robot",
]


def __getattr__(name: str) -> Any:
    """A name that left this module (for the policy registry, ``NAMED``, ...; for :mod:`fpgym.residual`,
    ``ResidualSpace``, ``Corrector``, ...) is an ``AttributeError`` naming its new home
    (:data:`fpgym.retired.MOVED_NAMES`)."""
    from fpgym.retired import moved_name

    raise moved_name(__name__, name)
