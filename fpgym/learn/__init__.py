"""Learning: trainers and their data (above :mod:`fpgym.eval`, which they use to score what they learn).

* :mod:`fpgym.learn.rl_training` — residual (or from-scratch) RL with stable-baselines3: one run, its resumable
  checkpoints (``train.py``; extra ``train``).
* :mod:`fpgym.learn.sweep` — sweeps of runs, on Ray or in this process, each run's failure its own, resumable
  (``train.py --sweep``; extra ``train``).
* :mod:`fpgym.learn.bc_training` — behaviour cloning on demonstrations (extras ``offline`` and ``train``).
* :mod:`fpgym.learn.demonstrations` — expert demonstrations as Minari datasets (extra ``offline``): expert, noisy and
  replay kinds, with the policy observation and the expert's action per step.
* :mod:`fpgym.learn.dagger` — DAgger with the expert as the online teacher (extras ``offline`` and ``train``).
* :mod:`fpgym.learn.offline_rl` — TD3+BC with d3rlpy on the datasets (extra ``offline-rl``).
* :mod:`fpgym.learn.zoo` — the RL Baselines3 Zoo hook (``--gym-packages fpgym.learn.zoo``) and the export of zoo
  runs (extra ``zoo``).

What a trainer writes, evaluation reads without importing it: the run folder (:mod:`fpgym.policies.saved_run`)
and the BC policy file (:mod:`fpgym.policies.bc_policy`).
"""
