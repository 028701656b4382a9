"""Module paths and names that fpgym no longer has, and where each went: importing one fails in one line naming
its new home, as Gymnasium registers a retired env id to an error that names its successor.

======================  ================================================================
retired path            its new home
======================  ================================================================
fpgym.evaluation        fpgym.eval.runner
fpgym.benchmark         fpgym.eval.protocol (the evaluation protocol)
fpgym.expert_range      fpgym.eval.expert_range
fpgym.contactgrid       fpgym.eval.contact_grid
fpgym.scaleout          fpgym.eval.scaleout
fpgym.runs              fpgym.policies.saved_run; make_run_env, check_compatible: fpgym.eval.run_env
fpgym.training          fpgym.learn.rl_training
fpgym.bc                fpgym.learn.bc_training; BCPolicy: fpgym.policies.bc_policy
fpgym.datasets          fpgym.learn.demonstrations
fpgym.zoo               fpgym.learn.zoo (``--gym-packages`` and ``python -m`` too)
fpgym.bench             fpgym.tools.speed (the speed suite; ``python -m`` too)
fpgym.plots             fpgym.tools.plots
fpgym.peer_robosuite    fpgym.tools.peer_robosuite (run by path too)
fpgym.env_puma          fpgym.env (ContactEnv(robot="puma", ...): the ids' entry point)
fpgym.env_irb140        fpgym.env (ContactEnv(robot="irb140", ...))
fpgym.policies.         fpgym.residual.observation
observation
fpgym.wrappers.         fpgym.residual.wrapper (Residual; also fpgym.wrappers.Residual);
residual                ResidualReward, REWARD_TERMS, huber: fpgym.residual.reward
======================  ================================================================

The first thirteen were alias modules for one release, each warning that it would go; they went with issue 37.
The two env modules went when every id became a composition of :class:`fpgym.env.ContactEnv`, the last two when
the residual got its own package, :mod:`fpgym.residual` (issue 37). ``import fpgym``
puts :class:`RetiredFinder` first on ``sys.meta_path``, so that ``import fpgym.training`` (or ``python -m
fpgym.bench``) raises :class:`RetiredError`, a ``ModuleNotFoundError``, instead of a plain "No module named".
The names that left :mod:`fpgym.experts` — its policy tables, for the registry, and the residual's spaces and
corrector, for :mod:`fpgym.residual` — are :data:`MOVED_NAMES`: ``fpgym.experts.NAMED`` is an ``AttributeError``
naming ``fpgym.policies.registry.EXPERTS``.
"""

from __future__ import annotations

import sys
from importlib.abc import MetaPathFinder
from typing import Any

RETIRED: dict[str, tuple[str, ...]] = {
    "fpgym.evaluation": ("fpgym.eval.runner",),
    "fpgym.benchmark": ("fpgym.eval.protocol",),
    "fpgym.expert_range": ("fpgym.eval.expert_range",),
    "fpgym.contactgrid": ("fpgym.eval.contact_grid",),
    "fpgym.scaleout": ("fpgym.eval.scaleout",),
    "fpgym.runs": ("fpgym.policies.saved_run", "fpgym.eval.run_env"),
    "fpgym.training": ("fpgym.learn.rl_training",),
    "fpgym.bc": ("fpgym.learn.bc_training", "fpgym.policies.bc_policy"),
    "fpgym.datasets": ("fpgym.learn.demonstrations",),
    "fpgym.zoo": ("fpgym.learn.zoo",),
    "fpgym.bench": ("fpgym.tools.speed",),
    "fpgym.plots": ("fpgym.tools.plots",),
    "fpgym.peer_robosuite": ("fpgym.tools.peer_robosuite",),
    "fpgym.env_puma": ("fpgym.env",),
    "fpgym.env_irb140": ("fpgym.env",),
    "fpgym.policies.observation": ("fpgym.residual.observation",),
    "fpgym.wrappers.residual": ("fpgym.residual.wrapper", "fpgym.residual.reward"),
}
"""Each retired module path and the module(s) it moved to."""

MOVED_NAMES: dict[str, str] = {
    "fpgym.experts.NAMED": "fpgym.policies.registry.EXPERTS",
    "fpgym.experts.CLASSICAL": "fpgym.policies.registry.CLASSICAL",
    "fpgym.experts.NEEDS": "fpgym.policies.registry.REGISTRY (PolicySpec.interface)",
    "fpgym.experts.TASKS": "fpgym.policies.registry.REGISTRY (PolicySpec.modes)",
    "fpgym.experts.ENV_KWARGS": "fpgym.policies.registry.REGISTRY (PolicySpec.env_kwargs)",
    "fpgym.experts.BASELINES": "fpgym.policies.registry.REGISTRY (the pd row; fpgym.experts.make_baseline)",
    "fpgym.experts.supports": "fpgym.policies.registry.applies",
    "fpgym.experts.ResidualSpace": "fpgym.residual.space.ResidualSpace",
    "fpgym.experts.ACTION": "fpgym.residual.space.ACTION",
    "fpgym.experts.action_space": "fpgym.residual.space.action_space",
    "fpgym.experts.PUMA_ACTION_SPACE": "fpgym.residual.space.PUMA_ACTION_SPACE",
    "fpgym.experts.SURFACE_SPACE": "fpgym.residual.space.SURFACE_SPACE",
    "fpgym.experts.INSERT_SPACE": "fpgym.residual.space.INSERT_SPACE",
    "fpgym.experts.IRB140_ACTION_SPACE": "fpgym.residual.space.IRB140_ACTION_SPACE",
    "fpgym.experts.additive_act": "fpgym.residual.corrector.additive_act",
    "fpgym.experts.Correctable": "fpgym.residual.corrector.Correctable",
    "fpgym.experts.Corrector": "fpgym.residual.corrector.Corrector",
}
"""Names that left :mod:`fpgym.experts`: for the policy registry, and for :mod:`fpgym.residual`."""


class RetiredError(ModuleNotFoundError):
    """An import of a retired module path (:data:`RETIRED`), in one line naming where it went."""


def message(old: str) -> str:
    """``fpgym.training was removed; import fpgym.learn.rl_training instead`` (one line)."""
    return f"{old} was removed; import {' / '.join(RETIRED[old])} instead"


class RetiredFinder(MetaPathFinder):
    """A meta-path finder that refuses the retired paths of :data:`RETIRED` with :class:`RetiredError`."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> None:
        """Raises :class:`RetiredError` for a retired path; ``None`` (not mine) for any other."""
        if fullname in RETIRED:
            raise RetiredError(message(fullname), name=fullname)
        return None


def install() -> None:
    """Puts one :class:`RetiredFinder` first on ``sys.meta_path`` (again: nothing)."""
    if not any(isinstance(finder, RetiredFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, RetiredFinder())


def moved_name(module: str, name: str) -> AttributeError:
    """The ``AttributeError`` of a module-level ``__getattr__``: naming the new home of a moved name
    (:data:`MOVED_NAMES`), else Python's own message."""
    key = f"{module}.{name}"
    if key in MOVED_NAMES:
        return AttributeError(f"{key} was removed; use {MOVED_NAMES[key]}")
    return AttributeError(f"module {module!r} has no attribute {name!r}")
