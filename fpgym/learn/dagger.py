"""DAgger with the env's expert as the online teacher (extras ``offline`` and ``train``; behind
``baselines/dagger.py``).

Behaviour cloning learns on the expert's states only; once the clone drifts off them, nothing in its data says how
to come back (Ross, Gordon & Bagnell, "A reduction of imitation learning and structured prediction to no-regret
online learning", AISTATS 2011). DAgger rolls the clone out, asks the expert what it would have done in every state
the clone visited, adds those labels to the data and fits again. The simulator makes the teacher cheap: the expert
is a classical controller that can be called on any observation.

:func:`run` starts from behaviour cloning on Minari datasets (:func:`fpgym.learn.bc_training.train`, on the
policy observation by default), then for each round rolls out the current policy for ``episodes`` episodes at the
datasets' level and kwargs, with the expert riding along (:class:`fpgym.residual.observation.ExpertObserved`: it
builds the policy observation and gives the expert's action on every observation — one *expert query* per step),
executes the expert's action instead of the learner's with probability ``beta ** round`` per step (DAgger's
mixture; 0: the learner alone), adds the visited (policy observation, expert action) pairs to the aggregate and
refits from scratch. The teacher (``teacher``) is by default the expert whose signals the policy observation carries
(the datasets'); another classical controller can label instead — e.g. ``privileged``, which reads the episode's
ground truth: the student still sees only the policy observation, the teacher's labels carry what it knows. The
rollouts' reset seeds start at ``seed0`` and are refused where they meet the protocol's
evaluation seeds (:data:`fpgym.eval.protocol.EVAL_SEEDS`). The result's ``info["dagger"]`` records, per round, the
learner's episodes' success and e3 RMS (a training-level curve, never the report), the aggregate's size and the
expert queries.

Torch is imported only by the fit (:func:`fpgym.learn.bc_training.fit`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.learn.bc_training import BCConfig, BCPolicy, fit
from fpgym.policies.bc_policy import observed_by, residual_settings


@dataclass
class DAggerConfig:
    """DAgger's settings.

    Attributes:
        rounds: rollout-and-refit rounds after the behaviour-cloning start (>= 1).
        episodes: the learner's episodes per round (>= 1).
        seed0: the first rollout's reset seed (round r's episode j: ``seed0 + r·episodes + j``).
        beta: the probability, per step, that round r (1, 2, ...) executes the expert's action instead of the
            learner's is ``beta ** r`` (0: the learner alone; in [0, 1)).
        bc: the fit's settings (its ``observation`` must be ``"policy"`` for the expert's state to be seen; its
            ``label`` is what the start learns from the datasets).
        teacher: the classical controller that labels the rollouts (a name of
            :data:`fpgym.policies.registry.EXPERTS`; ``None``: the policy observation's expert, the datasets'
            teacher). It runs beside the expert riding along, on the same observations; the env kwargs it needs
            (its sensor) must be the datasets'.
    """

    rounds: int = 4
    episodes: int = 4
    seed0: int = 100_000
    beta: float = 0.0
    bc: BCConfig = field(default_factory=lambda: BCConfig(observation="policy", label="expert"))
    teacher: str | None = None

    def __post_init__(self) -> None:
        for name in ("rounds", "episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
        if not (isinstance(self.beta, (int, float)) and 0.0 <= self.beta < 1.0):
            raise ValueError(f"beta must be in [0, 1), got {self.beta!r}")
        if self.teacher is not None:
            from fpgym.policies.registry import EXPERTS

            if self.teacher not in EXPERTS:
                raise ValueError(f"unknown teacher {self.teacher!r}; choose one of {sorted(EXPERTS)}")
        seeds = set(range(int(self.seed0), int(self.seed0) + self.rounds * self.episodes))
        clash = sorted(seeds & set(EVAL_SEEDS))
        if clash:
            raise ValueError(
                f"rollout seeds {clash[0]}..{clash[-1]} are the protocol's evaluation seeds "
                "(fpgym.eval.protocol.EVAL_SEEDS): choose another seed0"
            )


def rollout(
    env_id: str, env_kwargs: dict[str, Any], policy: BCPolicy, seed: int, beta: float = 0.0, teacher: str | None = None
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """One episode of a policy on the policy observation with the expert riding along (module docstring).

    Args:
        env_id: a registered fpgym id.
        env_kwargs: its kwargs (with the level's ``randomize``).
        policy: a BC policy trained on the policy observation (``policy.info`` names its expert and history).
        seed: the reset seed (also of the β-mixture's draws).
        beta: the per-step probability of executing the teacher's action instead.
        teacher: the classical controller that labels (``None``: the expert riding along).

    Returns:
        ``(policy observations (T, n), expert actions (T, m), scorecard)``: every visited state with the
        teacher's label (T expert queries).
    """
    from fpgym.experts import make_expert
    from fpgym.policies.registry import expert_options
    from fpgym.residual.observation import ExpertObserved
    from fpgym.wrappers import Scorecard

    observed_of = observed_by(policy.info)
    if observed_of is None:
        raise ValueError("DAgger's learner must act on the policy observation (its info names no expert)")
    env = Scorecard(gym.make(env_id, **env_kwargs))
    expert, history = observed_of
    observed = ExpertObserved(env, policy, make_expert(env, **expert_options(expert)), history)
    observed.check(env)
    labeller = make_expert(env, **expert_options(teacher)) if teacher not in (None, expert) else None
    dtype = env.action_space.dtype
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    states, labels = [], []
    while True:
        action = observed(obs)
        label = np.asarray(observed.expert_action if labeller is None else labeller(obs), dtype=dtype)
        states.append(observed.last_policy_obs)
        labels.append(label)
        if beta > 0 and rng.random() < beta:
            action = label
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return np.array(states), np.array(labels), dict(info["scorecard"])


def _finite_mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def run(
    datasets: Any,
    config: DAggerConfig | None = None,
    out_dir: str = "runs/dagger",
    progress: Callable[[str], None] | None = None,
) -> BCPolicy:
    """DAgger from Minari datasets (module docstring); every round's policy is saved under ``out_dir`` as
    ``round<r>.npz`` (round 0: behaviour cloning), the last one is returned.

    Args:
        datasets: ``minari.MinariDataset`` s recorded with the policy observation
            (:func:`fpgym.learn.demonstrations.collect`).
        config: the settings (default :class:`DAggerConfig`).
        out_dir: where the rounds' policies go.
        progress: called with a line per round.

    Returns:
        The last round's policy; its ``info["dagger"]`` holds ``rounds`` (per round: ``seeds``, ``success``,
        ``force_err_rms_n`` of its learner episodes, ``transitions`` after it, ``expert_queries``),
        ``initial_transitions``, ``expert_queries`` (online, in all) and the settings.

    Raises:
        ValueError: as :func:`fpgym.learn.bc_training.train`; a fit on the env's observation; datasets without
            the policy observation.
    """
    from fpgym.learn import bc_training
    from fpgym.learn.demonstrations import fpgym_metadata, transitions

    cfg = config or DAggerConfig()
    if cfg.bc.observation != "policy":
        raise ValueError(
            "DAgger's learner must see the policy observation (bc.observation='policy'): the expert "
            "rides along to label its states"
        )
    if cfg.bc.label == "residual":
        raise ValueError(
            "DAgger of a dataset learns the classical teacher's actions; a residual run is taught by "
            "run_residual (dagger.py --teacher-run RUN)"
        )
    datasets = [datasets] if not isinstance(datasets, (list, tuple)) else list(datasets)
    record = fpgym_metadata(datasets[0])
    env_id, kwargs = record["env_id"], dict(record["env_kwargs"])
    if cfg.teacher is not None:
        from fpgym.policies.registry import policy_env_kwargs, supports, why_not

        if not supports(cfg.teacher, env_id):
            raise ValueError(f"teacher {cfg.teacher!r} does not apply to {env_id}: {why_not(cfg.teacher)}")
        missing = {k: v for k, v in policy_env_kwargs(cfg.teacher, env_id).items() if kwargs.get(k) != v}
        if missing:
            raise ValueError(
                f"teacher {cfg.teacher!r} needs the env kwargs {missing}, which {datasets[0].id} was not "
                "collected with (collect it with them)"
            )
    policy = bc_training.train(datasets, cfg.bc)
    if observed_by(policy.info) is None:
        raise ValueError(f"{datasets[0].id}: holds no policy observation (collected without it)")
    states, labels = transitions(datasets, "policy", cfg.bc.label)
    states_list, labels_list = [states], [labels]
    initial, queries = len(states), 0
    base_info = {k: v for k, v in policy.info.items() if k not in ("transitions", "config", "loss", "train_seconds")}
    os.makedirs(out_dir, exist_ok=True)
    rounds: list[dict[str, Any]] = []

    def save(policy: BCPolicy, r: int) -> str:
        path = os.path.join(out_dir, f"round{r}.npz")
        policy.info["dagger"] = {
            "round": r,
            "rounds": list(rounds),
            "initial_transitions": initial,
            "expert_queries": queries,
            "config": asdict(cfg),
        }
        return policy.save(path)

    save(policy, 0)
    if progress is not None:
        progress(f"round 0 (behaviour cloning): {initial} transitions, MSE {policy.info['loss']:.4g}")
    space = datasets[0].action_space
    for r in range(1, cfg.rounds + 1):
        seeds = [cfg.seed0 + (r - 1) * cfg.episodes + j for j in range(cfg.episodes)]
        cards = []
        for seed in seeds:
            x, y, card = rollout(env_id, kwargs, policy, seed, cfg.beta**r if cfg.beta else 0.0, cfg.teacher)
            states_list.append(x)
            labels_list.append(y)
            queries += len(x)
            cards.append(card)
        rounds.append(
            {
                "round": r,
                "seeds": seeds,
                "beta": cfg.beta**r if cfg.beta else 0.0,
                "success": _finite_mean([float(c["success"]) for c in cards]),
                "force_err_rms_n": _finite_mean([float(c["force_err_rms_n"]) for c in cards]),
                "steps": [int(c["steps"]) for c in cards],
                "expert_queries": queries,
                "transitions": int(sum(len(s) for s in states_list)),
            }
        )
        policy = fit(
            np.concatenate(states_list),
            np.concatenate(labels_list),
            space.low,
            space.high,
            cfg.bc,
            base_info,
            base=policy.base,
            ignore=policy.info.get("ignored"),
            base_scale=policy.base_scale,
            base_offset=policy.base_offset,
        )
        save(policy, r)
        if progress is not None:
            last = rounds[-1]
            progress(
                f"round {r}: learner success {last['success']:.2f}, e3 RMS {last['force_err_rms_n']:.3g} "
                f"(training level, seeds {seeds[0]}..{seeds[-1]}); {last['transitions']} transitions, "
                f"{queries} expert queries, MSE {policy.info['loss']:.4g}"
            )
    return policy


def residual_rollout(
    spec: Any,
    teacher: Callable[[np.ndarray], np.ndarray],
    student: Callable[[np.ndarray], np.ndarray] | None,
    seed: int,
    beta: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """One episode of a residual student over the run's expert, every policy step labelled by the teacher.

    The env is the teacher's (``spec.env`` with ``spec.env_kwargs``: its training level); the student and the
    teacher see the same policy observation (:class:`fpgym.residual.observation.ExpertCorrected` with the run's
    expert, space, authority, policy period and history), and the residual executed at a policy step is the
    teacher's with probability ``beta`` (``student=None``: always — a demonstration).

    Returns:
        ``(policy observations (T, n), the teacher's residuals (T, k), scorecard)`` at the T policy steps.
    """
    from fpgym.policies.registry import expert_corrected
    from fpgym.wrappers import Scorecard

    env = Scorecard(gym.make(spec.env, **spec.env_kwargs))
    rng = np.random.default_rng(seed)
    states: list[np.ndarray] = []
    labels: list[np.ndarray] = []

    def act(policy_obs: np.ndarray) -> np.ndarray:
        label = np.asarray(teacher(policy_obs), dtype=np.float32)
        states.append(policy_obs)
        labels.append(label)
        if student is None or (beta > 0 and rng.random() < beta):
            return label
        return student(policy_obs)

    corrected = expert_corrected(env, act, residual_settings(spec))
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(corrected(obs))
        if terminated or truncated:
            break
    env.close()
    return np.array(states), np.array(labels), dict(info["scorecard"])


def run_residual(
    teacher_source: str,
    config: DAggerConfig | None = None,
    demos: int = 4,
    out_dir: str = "runs/dagger",
    progress: Callable[[str], None] | None = None,
) -> BCPolicy:
    """Behaviour cloning, then DAgger, of a residual teacher: a saved residual run (e.g. ``train.py``'s SAC).

    The classical expert's demonstrations teach a clone poorly: the expert acts on internal states (its
    integrals, its finite differences, its state machine) that the policy observation shows only in part, a step
    late. A residual run is a policy *of* the policy observation, so a learner that sees the same observation can
    fit it exactly; and a residual student, like the teacher, corrects the expert at the current step
    (:class:`fpgym.residual.observation.ExpertCorrected`): a zero residual is the expert, so an imperfect fit
    errs around the expert, not around nothing.

    Round 0 rolls the teacher out for ``demos`` episodes (its demonstrations: reset seeds ``seed0``, ...) and fits
    the student on them (behaviour cloning); each round r = 1..``config.rounds`` then rolls the student out for
    ``config.episodes`` episodes (the teacher's residual executed with probability ``beta ** r`` per policy step),
    labels every policy step with the teacher's residual (one *teacher query* each), aggregates and refits. Every
    episode runs at the run's own training level and kwargs; the protocol's evaluation seeds are refused. Each
    round's policy is saved as ``round<r>.npz`` under ``out_dir``; its ``info`` records the run as ``teacher``,
    the ``residual`` settings, and under ``dagger`` the rounds' training-level success and e3 RMS, the aggregate's
    size and the queries.

    Args:
        teacher_source: the run folder (or its ``model.zip``), checked as the evaluation checks it.
        config: the rounds, episodes, ``seed0``, ``beta`` and the fit (:class:`DAggerConfig`; its ``teacher`` must be
            unset and the fit's ``ignore`` empty; the fit's ``observation``, ``label`` and ``base`` are recorded as
            ``"policy"``, ``"action"`` and ``"none"``: the teacher is the run, the label its residual, the network's
            output the whole residual).
        demos: the teacher's episodes of round 0 (>= 1).
        out_dir: where the rounds' policies go.
        progress: called with a line per round.

    Raises:
        ValueError: as :func:`fpgym.policies.registry.load_residual_run`; ``demos`` < 1; seeds that meet the
            protocol's evaluation seeds; a ``config.teacher`` or ``bc.ignore``.
    """
    cfg = config or DAggerConfig()
    if cfg.bc.ignore:
        raise ValueError("a residual DAgger's student sees the whole policy observation (bc.ignore must be empty)")
    cfg = dataclasses.replace(cfg, bc=dataclasses.replace(cfg.bc, observation="policy", label="action", base="none"))
    if isinstance(demos, bool) or not isinstance(demos, int) or demos < 1:
        raise ValueError(f"demos must be a whole number >= 1, got {demos!r}")
    if cfg.teacher is not None:
        raise ValueError("a residual DAgger's teacher is its run; leave config.teacher unset")
    clash = sorted(set(range(cfg.seed0, cfg.seed0 + demos + cfg.rounds * cfg.episodes)) & set(EVAL_SEEDS))
    if clash:
        raise ValueError(
            f"demonstration and rollout seeds {clash[0]}..{clash[-1]} are the protocol's evaluation seeds "
            "(fpgym.eval.protocol.EVAL_SEEDS): choose another seed0"
        )
    from fpgym.policies.registry import load_residual_run

    teacher = load_residual_run(teacher_source)
    spec = teacher.spec
    size = None
    info = {
        "env_id": spec.env,
        "env_kwargs": dict(spec.env_kwargs),
        "observation": "policy",
        "expert": spec.expert,
        "history": spec.history,
        "teacher": os.path.abspath(teacher_source),
        "residual": residual_settings(spec),
    }
    states_list: list[np.ndarray] = []
    labels_list: list[np.ndarray] = []
    rounds: list[dict[str, Any]] = []
    queries = 0

    def collect(r: int, seeds: list[int], student: BCPolicy | None, beta: float) -> None:
        nonlocal queries, size
        cards = []
        for seed in seeds:
            x, y, card = residual_rollout(spec, teacher, student, seed, beta)
            states_list.append(x)
            labels_list.append(y)
            size = y.shape[1]
            if student is not None:
                queries += len(x)
            cards.append(card)
        rounds.append(
            {
                "round": r,
                "seeds": seeds,
                "beta": beta if student is not None else 1.0,
                "success": _finite_mean([float(c["success"]) for c in cards]),
                "force_err_rms_n": _finite_mean([float(c["force_err_rms_n"]) for c in cards]),
                "steps": [int(c["steps"]) for c in cards],
                "expert_queries": queries,
                "transitions": int(sum(len(s) for s in states_list)),
            }
        )

    def refit_and_save(r: int) -> BCPolicy:
        ones = np.ones(size)
        policy = fit(np.concatenate(states_list), np.concatenate(labels_list), -ones, ones, cfg.bc, info)
        policy.info["dagger"] = {
            "round": r,
            "rounds": list(rounds),
            "initial_transitions": rounds[0]["transitions"],
            "expert_queries": queries,
            "demos": demos,
            "config": asdict(cfg),
        }
        os.makedirs(out_dir, exist_ok=True)
        policy.save(os.path.join(out_dir, f"round{r}.npz"))
        if progress is not None:
            last = rounds[-1]
            who = "teacher" if r == 0 and last["beta"] == 1.0 else "learner"
            progress(
                f"round {r}: {who} success {last['success']:.2f}, e3 RMS {last['force_err_rms_n']:.3g} "
                f"(training level, seeds {last['seeds'][0]}..{last['seeds'][-1]}); {last['transitions']} "
                f"transitions, {queries} teacher queries, MSE {policy.info['loss']:.4g}"
            )
        return policy

    collect(0, list(range(cfg.seed0, cfg.seed0 + demos)), None, 1.0)
    policy = refit_and_save(0)
    for r in range(1, cfg.rounds + 1):
        first = cfg.seed0 + demos + (r - 1) * cfg.episodes
        collect(r, list(range(first, first + cfg.episodes)), policy, cfg.beta**r if cfg.beta else 0.0)
        policy = refit_and_save(r)
    return policy


__all__ = ["DAggerConfig", "residual_rollout", "rollout", "run", "run_residual"]
