"""Evaluation: running policies on the envs and scoring them (above :mod:`fpgym.wrappers`, below
:mod:`fpgym.learn`: nothing here imports a trainer).

* :mod:`fpgym.eval.runner` — rollouts, jobs over local processes or Ray tasks, the scorecard tables
  (``baselines/evaluate.py``).
* :mod:`fpgym.eval.protocol` — the evaluation protocol: splits, evaluation and validation seeds, IQM and bootstrap
  confidence intervals, the strongest-classical row (``evaluate.py --protocol``).
* :mod:`fpgym.eval.run_env` — the env a saved run acts in, and the check that a saved model fits an env.
* :mod:`fpgym.eval.expert_range` — the experts' documented ranges and the check that they hold.
* :mod:`fpgym.eval.contact_grid` — per-physics-step contact quality over a grid; the friction along a path.
* :mod:`fpgym.eval.scaleout` — Ray start-up and an ordered map over Ray tasks (extra ``ray``).
"""
