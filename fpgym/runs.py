"""Deprecated alias of :mod:`fpgym.policies.saved_run` (the run folder, :class:`RunPolicy`) and
:mod:`fpgym.eval.run_env` (:func:`make_run_env`, :func:`check_compatible`), for one release (:mod:`fpgym._aliases`)."""

from fpgym._aliases import warn

warn(__name__)

from fpgym.eval.run_env import check_compatible, make_run_env  # noqa: E402,F401
from fpgym.policies.saved_run import *  # noqa: E402,F401,F403
from fpgym.policies.saved_run import FORMAT, MODEL_FILE, NORM_FILE, RUN_FILE, _load_sb3  # noqa: E402,F401
