"""The old module paths that still import for one release: each is an alias of the module it moved to, and
importing it emits a ``DeprecationWarning`` naming the new path. They go in the next release.

======================  ================================================================
old path                new path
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
======================  ================================================================

An alias module is the new module itself (:func:`alias` puts it in ``sys.modules`` under the old name), so every
name, private ones included, is there; ``fpgym.runs`` re-exports its two new homes. The policy tables that were
in :mod:`fpgym.experts` (``NAMED``, ``CLASSICAL``, ``NEEDS``, ``TASKS``, ``ENV_KWARGS``, ``BASELINES``,
``supports``) are rows and views of :mod:`fpgym.policies.registry` now (:data:`MOVED_NAMES`); they have no alias,
since :mod:`fpgym.experts` sits below the registry and must not import it.

The layer test (``tests/test_layers.py``) exempts the modules of :data:`ALIASES` and fails on any other module
that imports one.
"""

from __future__ import annotations

import importlib
import runpy
import sys
import warnings
from types import ModuleType

ALIASES: dict[str, tuple[str, ...]] = {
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
}
"""Each old module path and the module(s) it moved to (the first: where its module-level code went)."""

MOVED_NAMES: dict[str, str] = {
    "fpgym.experts.NAMED": "fpgym.policies.registry.EXPERTS",
    "fpgym.experts.CLASSICAL": "fpgym.policies.registry.CLASSICAL",
    "fpgym.experts.NEEDS": "fpgym.policies.registry.REGISTRY (PolicySpec.interface)",
    "fpgym.experts.TASKS": "fpgym.policies.registry.REGISTRY (PolicySpec.modes)",
    "fpgym.experts.ENV_KWARGS": "fpgym.policies.registry.REGISTRY (PolicySpec.env_kwargs)",
    "fpgym.experts.BASELINES": "fpgym.policies.registry.REGISTRY (the pd row; fpgym.experts.make_baseline)",
    "fpgym.experts.supports": "fpgym.policies.registry.applies",
}
"""Names that left :mod:`fpgym.experts` for the policy registry (no alias: see the module docstring)."""


def _message(old: str) -> str:
    return f"{old} is deprecated and goes in the next release; import {' / '.join(ALIASES[old])} instead"


def _importer_stacklevel() -> int:
    """``warnings.warn``'s stacklevel of the first frame that is not this module's, an alias module's or
    importlib's: the ``import`` that named the old path (``warnings`` itself skips importlib's bootstrap frames
    when it counts, so they are not counted here either)."""
    level, frame = 2, sys._getframe(2)  # 1: the caller of warn (alias / warn); 2: the alias module
    while frame is not None:
        file = frame.f_code.co_filename
        internal = "importlib" in file and "_bootstrap" in file
        name = frame.f_globals.get("__name__")
        facade = name == "fpgym" and frame.f_code.co_name == "__getattr__"  # fpgym.evaluation as an attribute
        if not (internal or facade or file == __file__ or name in ALIASES or "importlib" in file):
            return level
        level += 0 if internal else 1
        frame = frame.f_back
    return level


def alias(old: str) -> ModuleType:
    """Makes the alias module ``old`` the module it moved to (in ``sys.modules``, under the old name too), after a
    ``DeprecationWarning`` naming the new path; returns that module."""
    warnings.warn(_message(old), DeprecationWarning, stacklevel=_importer_stacklevel())
    module = importlib.import_module(ALIASES[old][0])
    sys.modules[old] = module
    return module


def warn(old: str) -> None:
    """The ``DeprecationWarning`` of an alias module that re-exports rather than becomes its new module."""
    warnings.warn(_message(old), DeprecationWarning, stacklevel=_importer_stacklevel())


def run_main(old: str) -> None:
    """Runs the moved module as ``__main__`` (``python -m <old>``), after the ``DeprecationWarning``."""
    warnings.warn(_message(old), DeprecationWarning, stacklevel=2)
    runpy.run_module(ALIASES[old][0], run_name="__main__", alter_sys=True)
