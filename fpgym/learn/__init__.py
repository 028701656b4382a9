"""Learning: trainers and their data (above :mod:`fpgym.eval`, which they use to score what they learn).

* :mod:`fpgym.learn.rl_training` — residual (or from-scratch) RL with stable-baselines3, sweeps (``train.py``;
  extra ``train``).
* :mod:`fpgym.learn.bc_training` — behaviour cloning on demonstrations (extras ``offline`` and ``train``).
* :mod:`fpgym.learn.demonstrations` — expert demonstrations as Minari datasets (extra ``offline``).
* :mod:`fpgym.learn.zoo` — the RL Baselines3 Zoo hook (``--gym-packages fpgym.learn.zoo``) and the export of zoo
  runs (extra ``zoo``).

What a trainer writes, evaluation reads without importing it: the run folder (:mod:`fpgym.policies.saved_run`)
and the BC policy file (:mod:`fpgym.policies.bc_policy`).
"""
