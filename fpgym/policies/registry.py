"""Which policy a name or a file means: the one table of fpgym's policies, :data:`REGISTRY`.

Each row is a :class:`PolicySpec`: a name (``"expert"``, ``"pd"``, ...) or a kind of policy file (a saved run's
``model.zip``, its run folder, a behaviour-cloned ``.npz``), with how to build the policy, the robot interface it
needs, the kind of task it is limited to, the env kwargs it needs (its sensor) and whether it is a classical controller
of the protocol's strongest-classical column. Everything that takes a policy by name reads this table: the runner
(:mod:`fpgym.eval.runner`), the protocol (:mod:`fpgym.eval.protocol`), the residual wrapper (its expert), the
trainers and ``baselines/evaluate.py``. :data:`CLASSICAL`, :data:`EXPERTS`, :data:`NAMES` and :data:`CLI_NAMES`
are views of it, never tables of their own.

Why it sits below the wrappers and the evaluation: :class:`fpgym.wrappers.Residual` takes its expert by name and
a saved run's record names its expert, and both sit below the evaluation, so the table sits below them too —
with the experts it builds underneath and the policy files it reads (:mod:`fpgym.policies.saved_run`,
:mod:`fpgym.policies.bc_policy`) beside it.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from fpgym.experts import WRIST_INTEGRAL_LOOP, make_baseline, make_expert
from fpgym.policies.bc_policy import BCPolicy, observed_by, residual_of
from fpgym.policies.saved_run import MODEL_FILE, RUN_FILE, RunPolicy, pack
from fpgym.registration import interface_kind, task_name
from fpgym.residual.observation import ExpertCorrected, ExpertObserved
from fpgym.validation import unknown_choice

Policy = Callable[[np.ndarray], np.ndarray]
Build = Callable[[str, Any, int, dict[str, bytes] | None], Policy]
"""``build(source, env, seed, files)``: the policy of a row (see :attr:`PolicySpec.build`)."""


@dataclass(frozen=True)
class PolicySpec:
    """One row of :data:`REGISTRY`: a policy name, or a kind of policy file.

    Attributes:
        name: the name; for a file kind, what its paths look like (``"*.zip"``).
        build: ``build(source, env, seed, files)`` → the policy ``obs → action``. ``source``: the name or the file's
            path; ``env``: the env it acts in (``None`` for a saved run, built before its env); ``seed``: the
            episode's seed (``random`` seeds its action space with it); ``files``: a saved run's files as bytes
            (:func:`fpgym.policies.saved_run.pack`; ``None``: read them from ``source``).
        interface: the robot interface it needs: ``"drives"`` (the PUMA's voltages), ``"link"`` (the IRB140's
            joint-target link) or ``None`` (any).
        modes: the task modes it is limited to (:attr:`fpgym.tasks.base.Task.mode`: ``"surface"``,
            ``"insertion"``; ``None``: every task).
        env_kwargs: the env kwargs it needs per robot interface (its sensor): the runner builds its env with them.
        classical: a classical controller the protocol's strongest-classical column takes the best of.
        expert: :func:`fpgym.experts.make_expert`'s options, for a classical controller a residual can sit over
            (``None``: not one).
        cli: ``baselines/evaluate.py --policy`` takes it (a file kind: an existing file of it).
        matches: a file kind's test of a source (``None``: a name, matched exactly).
        pack: a saved run's files as bytes, read once to ship them to another process; a row with it is built
            before its env and acts in the env its ``run.json`` describes (:func:`fpgym.eval.run_env.make_run_env`),
            and its ``build`` takes ``trust`` too (:func:`make_policy`).
    """

    name: str
    build: Build
    interface: str | None = None
    modes: tuple[str, ...] | None = None
    env_kwargs: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    classical: bool = False
    expert: Mapping[str, Any] | None = None
    cli: bool = True
    matches: Callable[[str], bool] | None = None
    pack: Callable[[str], dict[str, bytes]] | None = None


def _build_expert(source: str, env: Any, seed: int, files: dict[str, bytes] | None, **options: Any) -> Policy:
    return make_expert(env, **options)


def _build_pd(source: str, env: Any, seed: int, files: dict[str, bytes] | None) -> Policy:
    return make_baseline(env, "pd")


def _build_zero(source: str, env: Any, seed: int, files: dict[str, bytes] | None) -> Policy:
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    return lambda obs: zero


def _build_random(source: str, env: Any, seed: int, files: dict[str, bytes] | None) -> Policy:
    space = env.action_space
    space.seed(seed)
    return lambda obs: space.sample()


def _model_of(source: str) -> str:
    """A saved run's model file: ``source`` itself, or the ``model.zip`` in the run folder ``source``."""
    return os.path.join(source, MODEL_FILE) if os.path.isdir(source) else source


def _pack_run(source: str) -> dict[str, bytes]:
    return pack(_model_of(source))


def _build_saved_run(source: str, env: Any, seed: int, files: dict[str, bytes] | None, trust: bool = False) -> Policy:
    run = RunPolicy(files if files is not None else _pack_run(source), source, trust)
    if run.spec is not None:
        expert_options(run.spec.expert)  # a run over an expert this version does not know: refused here
    return run


def _build_bc(source: str, env: Any, seed: int, files: dict[str, bytes] | None) -> Policy:
    policy = BCPolicy.load(source)
    observed = observed_by(policy.info)
    if observed is None:
        return policy
    expert, history = observed  # a policy on the policy observation: its expert rides along (or is corrected)
    try:
        options = expert_options(expert)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    residual = residual_of(policy.info)
    if residual is not None:
        return expert_corrected(env, policy, residual)
    return ExpertObserved(env, policy, make_expert(env, **options), history)


def _is_run_folder(source: str) -> bool:
    return os.path.isdir(source) and any(os.path.isfile(os.path.join(source, name)) for name in (MODEL_FILE, RUN_FILE))


def _classical(name: str, options: dict[str, Any], interface: str | None = None, **spec: Any) -> PolicySpec:
    """A row for one of :func:`fpgym.experts.make_expert`'s controllers."""
    return PolicySpec(
        name, functools.partial(_build_expert, **options), interface, expert=MappingProxyType(options), **spec
    )


WRIST = MappingProxyType({"drives": MappingProxyType({"wrist_sensor": True})})
"""The env kwargs of a policy whose force loop reads the PUMA's wrist sensor (a sensor adds observations and
changes nothing of the plant or its draws)."""

REGISTRY: tuple[PolicySpec, ...] = (
    _classical("expert", {}, classical=True),
    _classical("expert-ours", {"variant": "ours"}, "drives", cli=False),
    _classical("expert-lq", {"variant": "lq"}, "drives"),
    _classical("expert-paper", {"variant": "paper"}, "drives"),
    _classical("observer", {"force_feedback": "observer"}, "drives", classical=True),
    _classical("expert-wrist", {"force_feedback": "wrist"}, "drives", env_kwargs=WRIST, classical=True),
    _classical(
        "wrist-integral", {"force_feedback": "wrist", **WRIST_INTEGRAL_LOOP}, "drives", env_kwargs=WRIST, classical=True
    ),
    _classical("adaptive-stiffness", {"adaptive_stiffness": True}, "link", modes=("surface",), classical=True),
    _classical("expert-scheduled", {"gain_schedule": True}, "link", modes=("surface",)),
    _classical("jam-aware", {"jam_aware": True}, "link", modes=("insertion",), classical=True),
    _classical("privileged", {"privileged": True}, classical=True),
    _classical(
        "privileged-wrist", {"privileged": True, "force_feedback": "wrist"}, "drives", env_kwargs=WRIST, classical=True
    ),
    _classical(
        "privileged-integral",
        {"privileged": True, "force_feedback": "wrist", **WRIST_INTEGRAL_LOOP},
        "drives",
        env_kwargs=WRIST,
        classical=True,
    ),
    _classical("privileged-observer", {"privileged": True, "force_feedback": "observer"}, "drives", classical=True),
    PolicySpec("pd", _build_pd, "drives"),
    PolicySpec("zero", _build_zero),
    PolicySpec("random", _build_random),
    PolicySpec("*.zip", _build_saved_run, matches=lambda s: s.endswith(".zip"), pack=_pack_run),
    PolicySpec("*.npz", _build_bc, cli=False, matches=lambda s: s.endswith(".npz")),
    PolicySpec("run folder", _build_saved_run, cli=False, matches=_is_run_folder, pack=_pack_run),
)
"""Every policy by name, then every kind of policy file, in this order (a name is matched first, exactly):

* ``expert`` — the env's expert (:func:`fpgym.experts.make_expert`); ``expert-ours`` / ``expert-lq`` / ``expert-paper``
  — the PUMA expert's variants (``expert-ours`` spells out its default); ``observer`` — the PUMA expert's force loop
  on a generalized-momentum observer with the joint friction calibrated per episode (sensorless,
  :mod:`fpgym.experts.observer`); ``expert-wrist`` — the PUMA expert's force loop on the wrist sensor;
  ``wrist-integral`` — the plain integral loop on the same reading (:data:`fpgym.experts.WRIST_INTEGRAL_LOOP`: the
  floor of the wrist track); ``adaptive-stiffness`` — the IRB140 expert with its axial gains adapted to the contact
  stiffness it estimates online (surface tasks; docs/position_force.md, "Adaptive stiffness"); ``expert-scheduled``
  — the earlier schedule on an estimated stiffness, a measured negative kept callable by name (worse than the
  fixed-gain expert; not a classical baseline); ``jam-aware`` — the IRB140 expert under a jam supervisor that backs
  the peg off and tilts it when the wrist wrench says it is wedged (insertion;
  :class:`fpgym.experts.insertion.JamAwarePolicy`); ``privileged`` — the model-privileged expert (the
  episode's ground truth); ``privileged-wrist`` — the same with the PUMA's force loop on the wrist sensor;
  ``privileged-integral`` — the same with the plain integral loop on it (``wrist-integral``'s);
  ``privileged-observer`` — ``observer`` given the episode's true friction and masses (no calibration) and its
  true plan;
* ``pd`` — the impedance baseline (:func:`fpgym.experts.make_baseline`); ``zero``; ``random`` (uniform actions);
* files: a stable-baselines3 ``model.zip`` with its run files beside it, or its run folder
  (:class:`fpgym.policies.saved_run.RunPolicy`); a behaviour-cloned ``.npz``
  (:class:`fpgym.policies.bc_policy.BCPolicy`; one trained on the policy observation acts with its expert riding
  along, :class:`fpgym.residual.observation.ExpertObserved`; a residual one corrects its expert,
  :class:`fpgym.residual.observation.ExpertCorrected`).
"""

_BY_NAME: dict[str, PolicySpec] = {spec.name: spec for spec in REGISTRY if spec.matches is None}
_FILE_KINDS: tuple[PolicySpec, ...] = tuple(spec for spec in REGISTRY if spec.matches is not None)

NAMES: tuple[str, ...] = tuple(_BY_NAME)
"""Every policy name."""
CLI_NAMES: tuple[str, ...] = tuple(name for name, spec in _BY_NAME.items() if spec.cli)
"""The names ``baselines/evaluate.py --policy`` offers."""
CLASSICAL: tuple[str, ...] = tuple(name for name, spec in _BY_NAME.items() if spec.classical)
"""The classical controllers the protocol's strongest-classical column takes the best of (where they apply), in
the order its ties go by."""
EXPERTS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {name: spec.expert for name, spec in _BY_NAME.items() if spec.expert is not None}
)
"""The classical controllers by name, each with :func:`fpgym.experts.make_expert`'s options: what a residual can
sit over (:class:`fpgym.wrappers.Residual`'s ``expert``, a run's ``expert``)."""
NEEDS_TEXT: Mapping[str, str] = MappingProxyType(
    {"drives": "the PUMA's voltage interface", "link": "the IRB140's joint-target link"}
)
"""What each robot interface is, for a notice that a policy needs it."""


def find(source: str) -> PolicySpec | None:
    """The row of a policy name or a policy file (``None``: neither)."""
    spec = _BY_NAME.get(source)
    if spec is not None:
        return spec
    return next((kind for kind in _FILE_KINDS if kind.matches is not None and kind.matches(source)), None)


def lookup(source: str) -> PolicySpec:
    """The row of a policy name or a policy file.

    Raises:
        ValueError: neither a name nor a file of a known kind.
    """
    spec = find(source)
    if spec is None:
        kinds = ", ".join(kind.name for kind in _FILE_KINDS)
        raise ValueError(unknown_choice("policy", source, NAMES, f" or a file ({kinds})"))
    return spec


def expert_options(name: str) -> Mapping[str, Any]:
    """:func:`fpgym.experts.make_expert`'s options of a classical controller a residual can sit over.

    Raises:
        ValueError: not one of :data:`EXPERTS`.
    """
    if name not in EXPERTS:
        raise ValueError(unknown_choice("expert", name, sorted(EXPERTS)))
    return EXPERTS[name]


def expert_corrected(env: Any, policy: Policy, residual: Mapping[str, Any]) -> ExpertCorrected:
    """``policy`` (``policy_obs → a``) acting on ``env``'s own action as a residual over its expert, with the
    settings ``residual`` (:data:`fpgym.policies.bc_policy.RESIDUAL_KEYS`: a BC file's ``residual`` record, or
    :func:`fpgym.policies.bc_policy.residual_settings` of a saved run).

    Raises:
        ValueError: an expert this version does not know, or settings :class:`ExpertCorrected` refuses.
    """
    return ExpertCorrected(
        env,
        policy,
        make_expert(env, **expert_options(residual["expert"])),
        residual["scale"],
        residual["space"],
        residual["policy_period"],
        residual["history"],
    )


def load_residual_run(source: str) -> RunPolicy:
    """A saved residual run (a run folder or its ``model.zip``) as a policy of the policy observation: its checked
    :class:`fpgym.policies.saved_run.RunPolicy`, ``policy_obs → a``, over its expert (``run.spec``: the expert,
    space, authority, policy period and history it acts with; :class:`fpgym.residual.observation.ExpertCorrected`
    acts it on the bare env). A residual teacher (:func:`fpgym.learn.dagger.run_residual`) or a replay actor
    (:func:`fpgym.learn.demonstrations.collect`).

    Raises:
        ValueError: a run that is not a residual policy on the policy observation (from scratch, or on the env's
            observation), over an expert this version does not know, or whose files fail their checks
            (:class:`fpgym.policies.saved_run.RunFileError`, one line).
    """
    run = RunPolicy(pack(os.path.join(source, MODEL_FILE) if os.path.isdir(source) else source), source)
    spec = run.spec
    if spec is None or not spec.residual or spec.observation != "policy":
        raise ValueError(
            f"{source}: a residual teacher must be a residual run on the policy observation (train.py's "
            "default), not a policy of the whole action or of the env's observation"
        )
    expert_options(spec.expert)
    return run


def make_policy(name: str, env: Any, seed: int, model: dict[str, bytes] | None = None, trust: bool = False) -> Policy:
    """The policy a name or a file means (:data:`REGISTRY`), for ``env`` and the episode's ``seed``.

    Args:
        name: a policy name, or the path of a policy file.
        env: the env it acts in (a saved run: ``None`` will do, it is built before its env).
        seed: the episode's seed.
        model: a saved run's files as bytes, if the caller has read them (:func:`fpgym.policies.saved_run.pack`).
        trust: a saved model that loads only by unpickling (a plain SB3 zip, a first-format run) is loaded
            (:class:`fpgym.policies.saved_run.RunPolicy`); otherwise it is refused.

    Raises:
        ValueError: neither a name nor a file of a known kind; a bad or untrusted run file
            (:class:`fpgym.policies.saved_run.RunFileError`).
    """
    spec = lookup(name)
    if spec.pack is not None:
        return spec.build(name, env, seed, model, trust=trust)  # type: ignore[call-arg]
    return spec.build(name, env, seed, model)


def applies(policy: str, interface: str, mode: str | None = None) -> bool:
    """Whether a policy applies to envs with this robot interface (``"drives"`` or ``"link"``) and task mode
    (``"surface"``, ``"insertion"``; ``None``: any). A file, or a name not in the table, is assumed to fit the env
    it is given."""
    spec = find(policy)
    if spec is None or spec.matches is not None:
        return True
    return (spec.interface is None or spec.interface == interface) and (
        mode is None or spec.modes is None or mode in spec.modes
    )


def supports(policy: str, env_id: str) -> bool:
    """Whether a policy applies to a registered env (:func:`applies` with the id's robot interface and task: the
    ``pd`` baseline and the torque-split variants need the PUMA's voltage interface, ``adaptive-stiffness`` and
    ``expert-scheduled`` the IRB140's surface tasks, ``jam-aware`` its insertion; a saved model is assumed to match
    the env it is evaluated on)."""
    from fpgym.tasks import task_class

    spec = find(policy)
    if spec is not None and spec.matches is not None:
        return True
    return applies(policy, interface_kind(env_id), task_class(task_name(env_id)).mode)


def why_not(policy: str) -> str:
    """What a policy needs that an env it does not apply to lacks (for a one-line skip notice)."""
    spec = find(policy)
    need = NEEDS_TEXT.get(spec.interface) if spec is not None and spec.interface else None
    modes = spec.modes if spec is not None else None
    parts = [f"it needs {need}" if need else "", f"it applies to the {'/'.join(modes)} tasks" if modes else ""]
    return " and ".join(p for p in parts if p) or "it does not apply"


def policy_env_kwargs(policy: str, env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The env kwargs a policy is evaluated with on an id: ``env_kwargs`` plus the sensor it needs there
    (:attr:`PolicySpec.env_kwargs`: on the PUMA ids ``expert-wrist`` and ``privileged-wrist`` →
    ``wrist_sensor=True``)."""
    kind = interface_kind(env_id)
    spec = find(policy)
    needed = spec.env_kwargs.get(kind, {}) if spec is not None else {}
    return {**needed, **(env_kwargs or {})}


__all__ = [
    "CLASSICAL",
    "CLI_NAMES",
    "EXPERTS",
    "NAMES",
    "REGISTRY",
    "PolicySpec",
    "applies",
    "expert_corrected",
    "expert_options",
    "find",
    "interface_kind",
    "load_residual_run",
    "lookup",
    "make_policy",
    "policy_env_kwargs",
    "supports",
    "why_not",
]
