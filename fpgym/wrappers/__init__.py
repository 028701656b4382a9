"""Wrappers on top of the fpgym envs: scorecard, residual actions, Rerun recording (rerun is imported only when
a recorder is created)."""

from fpgym.residual.reward import ResidualReward
from fpgym.residual.wrapper import Residual
from fpgym.wrappers.rerun_recorder import RerunRecorder
from fpgym.wrappers.scorecard import SCORECARD_KEYS, Scorecard, summarize

__all__ = ["SCORECARD_KEYS", "RerunRecorder", "Residual", "ResidualReward", "Scorecard", "summarize"]
