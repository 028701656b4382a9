"""The residual learner's validation curve and its acceptance gate (docs/learning.md, "The residual learner").

Every ``eval_freq`` policy steps of a run, :class:`ValidationCurve`

1. with the gate (recipe ``gated``, :data:`fpgym.residual.defaults.RECIPES`), once the actor learns: scores the
   *candidate* — the actor as training has left it, deterministic — on the gate's episodes (validation seeds
   :data:`GATE_SEEDS`, at the training level) and compares it with the *deployed* actor's score on the same
   episodes. The candidate is deployed if it is no worse (:func:`no_worse`): its success rate at least the
   deployed one's, its mean e3 RMS and mean e3 max at most the deployed one's. Otherwise the actor's weights go
   back to the deployed ones (the critic keeps what it learned). A high-confidence policy improvement test in its
   plainest form (Thomas et al. 2015, "High Confidence Policy Improvement"): the deployed policy changes only on
   evidence, on episodes, that it is no worse.
   The observation normalisation is frozen when the actor starts learning, so a deployed actor's score stays its
   score (the same weights, statistics and seeds give the same episodes);
2. scores the deployed actor on the curve's episodes (the first ``eval_episodes`` validation seeds,
   :data:`fpgym.eval.protocol.VALIDATION_SEEDS`, at the id's headline level), full episodes, deterministic —
   the learning curve's point. Its x axis counts every policy step the run has taken, the zero-residual warm-up
   and the critic's warm-up included (``timesteps``; ``env_steps`` = that × the policy period).

Without the gate the deployed actor is the candidate (step 2 only). The gate's seeds and the curve's are disjoint,
and neither is the protocol's evaluation seeds: a curve point is not a figure the gate selected on, and the
protocol's rows (``baselines/learning_table.py``) are on seeds neither saw.

Imported only by the training (torch through stable-baselines3).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from fpgym.eval.protocol import VALIDATION_SEEDS
from fpgym.eval.run_env import make_run_env
from fpgym.policies.saved_run import RunSpec

GATE_SEEDS: tuple[int, ...] = tuple(VALIDATION_SEEDS[10:])
"""The gate's episode seeds: the second half of the validation seeds (the curve takes the first ``eval_episodes``,
at most 10, of the first half)."""

KEYS = ("force_err_rms_n", "force_err_max_n", "pos_err_max_m", "success")
"""The scorecard keys a curve point averages."""


def score_model(model: Any, spec: RunSpec, seeds: Sequence[int], level: str) -> list[dict[str, Any]]:
    """The scorecards of ``model``'s deterministic policy, as it stands, on one full episode per seed at ``level``,
    in the env its run trains in (:func:`fpgym.eval.run_env.make_run_env`), behind its ``VecNormalize``'s current
    statistics — how ``evaluate.py`` scores the saved run. A diverged episode's card is kept (its e3 as it is)."""
    venv = model.get_vec_normalize_env()
    cards = []
    for seed in seeds:
        env = make_run_env(spec, {"randomize": level})
        try:
            obs, _ = env.reset(seed=int(seed))
            while True:
                norm = venv.normalize_obs(obs) if venv is not None else obs
                action, _ = model.predict(norm, deterministic=True)
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    break
        finally:
            env.close()
        cards.append(dict(info["scorecard"]))
    return cards


def summary(cards: Sequence[dict[str, Any]]) -> dict[str, float]:
    """The mean of each of :data:`KEYS` over ``cards``' finite values (nan where there are none: an episode too
    short to be scored); a diverged episode makes the e3 RMS ``inf`` (the gate refuses it)."""
    row: dict[str, float] = {"episodes": float(len(cards))}
    for key in KEYS:
        values = [float(c[key]) for c in cards if math.isfinite(float(c[key]))]
        row[key] = float(np.mean(values)) if values else math.nan
    if any(bool(c.get("diverged", False)) for c in cards):
        row["force_err_rms_n"] = math.inf
    return row


def no_worse(candidate: dict[str, float], deployed: dict[str, float]) -> bool:
    """The gate's test: the candidate's success rate at least the deployed one's, and its mean e3 RMS and mean e3
    max (the papers' two force figures) at most the deployed one's."""
    if candidate["success"] < deployed["success"]:
        return False
    for key in ("force_err_rms_n", "force_err_max_n"):
        value, deployed_value = candidate[key], deployed[key]
        if math.isnan(value) and math.isnan(deployed_value):  # episodes too short to be scored: success decides
            continue
        if not math.isfinite(value) or value > deployed_value:
            return False
    return True


MAX_DIP_RATIO = 1.2
"""The most a curve point's mean e3 RMS may exceed its base's (step 0) by, as a ratio (issue 40's "done when")."""
MAX_SUCCESS_DROP = 0.1
"""The most a curve point's success rate may fall below its base's."""


def worst_dip(rows: Sequence[dict[str, float]]) -> tuple[float, float]:
    """``(the largest e3 RMS of the curve's points over its first's, the largest fall of success below the
    first's)`` — the first point (step 0) is the untrained residual, i.e. its base. A non-finite e3: ``inf``."""
    base = rows[0]
    ratio, drop = 1.0, 0.0
    for row in rows[1:]:
        e3 = float(row["force_err_rms_n"])
        ratio = max(ratio, e3 / float(base["force_err_rms_n"]) if math.isfinite(e3) else math.inf)
        drop = max(drop, float(base["success"]) - float(row["success"]))
    return ratio, drop


def curve_holds(rows: Sequence[dict[str, float]]) -> bool:
    """Whether no point of the curve is worse than its base by more than :data:`MAX_DIP_RATIO` in e3 RMS or
    :data:`MAX_SUCCESS_DROP` in success."""
    ratio, drop = worst_dip(rows)
    return ratio <= MAX_DIP_RATIO and drop <= MAX_SUCCESS_DROP + 1e-12


class ValidationCurve(BaseCallback):
    """The learning curve on validation episodes, with the acceptance gate (module docstring).

    Args:
        spec: the run's :class:`~fpgym.policies.saved_run.RunSpec` (its env).
        eval_freq: policy steps between points.
        curve_seeds, curve_level: the curve's episodes.
        policy_period: env steps per policy step (the ``env_steps`` column).
        gate_seeds, gate_level: the gate's episodes (empty: no gate).
        actor_starts: the policy step from which the actor learns (before it the candidate is the deployed actor:
            no gate check, no freeze).
    """

    COLUMNS = (
        "timesteps",
        "env_steps",
        "episodes",
        *KEYS,
        "candidate_force_err_rms_n",
        "candidate_success",
        "accepted",
    )

    def __init__(
        self,
        spec: RunSpec,
        eval_freq: int,
        curve_seeds: Sequence[int],
        curve_level: str,
        policy_period: int = 1,
        gate_seeds: Sequence[int] = (),
        gate_level: str = "train",
        actor_starts: int = 0,
    ) -> None:
        super().__init__()
        self.spec, self.freq = spec, int(eval_freq)
        self.curve_seeds, self.curve_level = tuple(curve_seeds), curve_level
        self.gate_seeds, self.gate_level = tuple(gate_seeds), gate_level
        self.policy_period, self.actor_starts = int(policy_period), int(actor_starts)
        self.rows: list[dict[str, float]] = []
        self.deployed_score: dict[str, float] | None = None
        self._deployed: dict[str, Any] | None = None
        self._next = self.freq
        self._last = -1

    @property
    def gated(self) -> bool:
        """Whether the gate decides what is deployed."""
        return bool(self.gate_seeds)

    # ------------------------------------------------------------------ SB3 callback
    def _on_training_start(self) -> None:
        self._next = (int(self.num_timesteps) // self.freq + 1) * self.freq
        if self.gated and self._deployed is None:  # (a resumed run's: its checkpoint's, load_deployed)
            self._deployed = self._actor_state()
        if self.num_timesteps >= self.actor_starts:
            self._freeze()
        if not self.rows:  # step 0: the untrained residual, which is its base
            self._check()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.actor_starts:
            self._freeze()
        if self.num_timesteps >= self._next:
            self._next += self.freq
            self._check()
        return True

    def _on_training_end(self) -> None:
        if self.num_timesteps != self._last:
            self._check()

    # ------------------------------------------------------------------ the gate and the curve
    def _check(self) -> None:
        step = int(self.num_timesteps)
        self._last = step
        candidate: dict[str, float] | None = None
        accepted = math.nan
        if self.gated and step > self.actor_starts:
            if self.deployed_score is None:  # the base's score, at the first check (a run that ends before never pays)
                trained = self._actor_state()
                self._restore(self._deployed)
                self.deployed_score = self._score(self.gate_seeds, self.gate_level)
                self._restore(trained)
            candidate = self._score(self.gate_seeds, self.gate_level)
            accepted = float(no_worse(candidate, self.deployed_score))
            if accepted:
                self._deployed, self.deployed_score = self._actor_state(), candidate
            else:
                self._restore(self._deployed)
        row = {"timesteps": float(step), "env_steps": float(step * self.policy_period)}
        row.update(self._score(self.curve_seeds, self.curve_level))
        row["candidate_force_err_rms_n"] = candidate["force_err_rms_n"] if candidate else math.nan
        row["candidate_success"] = candidate["success"] if candidate else math.nan
        row["accepted"] = accepted
        self.rows.append(row)
        for key in KEYS:
            if math.isfinite(row[key]):
                self.logger.record(f"validation/{key}", row[key])

    def _score(self, seeds: Sequence[int], level: str) -> dict[str, float]:
        return summary(score_model(self.model, self.spec, seeds, level))

    def _freeze(self) -> None:
        if self.gated:
            venv = self.model.get_vec_normalize_env()
            if venv is not None:
                venv.training = False

    def _actor_state(self) -> dict[str, Any]:
        state = {"actor": copy.deepcopy(self.model.actor.state_dict())}
        target = getattr(self.model, "actor_target", None)
        if target is not None:
            state["actor_target"] = copy.deepcopy(target.state_dict())
        return state

    def _restore(self, state: dict[str, Any] | None) -> None:
        if state is None:
            return
        self.model.actor.load_state_dict(state["actor"])
        if "actor_target" in state:
            self.model.actor_target.load_state_dict(state["actor_target"])

    def deploy(self) -> None:
        """Puts the deployed actor in the model (what the run saves): with the gate, the last one it accepted."""
        if self.gated:
            self._restore(self._deployed)

    # ------------------------------------------------------------------ checkpoints and files
    def save_deployed(self, path: str) -> bool:
        """With the gate, writes the deployed actor's weights to ``path`` (a checkpoint's file: the model there is
        the candidate); returns whether it did."""
        if not (self.gated and self._deployed is not None):
            return False
        import torch

        torch.save(self._deployed, path)
        return True

    def load_deployed(self, path: str) -> None:
        """The deployed actor of a checkpoint (:meth:`save_deployed`; tensors only, nothing unpickled)."""
        import torch

        self._deployed = torch.load(path, map_location="cpu", weights_only=True)

    def state(self) -> dict[str, Any]:
        """The curve and the gate's deployed score, as JSON data (a checkpoint's: :meth:`restore`)."""
        return {"rows": self.rows, "deployed_score": self.deployed_score}

    def restore(self, state: dict[str, Any]) -> None:
        """Continues the curve of a checkpoint (:meth:`state`; its deployed actor: :meth:`load_deployed`)."""
        self.rows = [dict(row) for row in state["rows"]]
        self.deployed_score = state.get("deployed_score")
        self._last = int(self.rows[-1]["timesteps"]) if self.rows else -1

    def write(self, path: str) -> None:
        """The curve as CSV (:attr:`COLUMNS`)."""
        with open(path, "w", encoding="utf-8") as f:
            f.write(",".join(self.COLUMNS) + "\n")
            for row in self.rows:
                f.write(",".join(f"{row[k]:.6g}" for k in self.COLUMNS) + "\n")


__all__ = [
    "GATE_SEEDS",
    "KEYS",
    "MAX_DIP_RATIO",
    "MAX_SUCCESS_DROP",
    "ValidationCurve",
    "curve_holds",
    "no_worse",
    "score_model",
    "summary",
    "worst_dip",
]
