# RL Baselines3 Zoo hyperparameters: residual SAC over each fpgym id's expert, with the settings of
# fpgym.learn.rl_training.TrainConfig (what train.py uses). From the repository root:
#
#   python -m rl_zoo3.train --algo sac --env fpgym/PumaPolish-v0 --gym-packages fpgym.learn.zoo \
#       -conf hyperparams/fpgym_sac.yml --seed 0 --num-threads 1 --eval-freq -1 -f logs
#   python -m fpgym.learn.zoo logs/sac/fpgym-PumaPolish-v0_1 --out runs/zoo_sac   # run.json etc. for evaluate.py
#
# --gym-packages fpgym.learn.zoo (rather than fpgym) also gives SAC/TD3 train.py's warm-up: a zero residual plus noise
# 0.1 for the first learning_starts policy steps instead of SB3's uniform actions (fpgym/learn/zoo.py says why).
# The wrappers, innermost first: the scorecard (info["scorecard"] at the end of an episode, logged by
# fpgym.learn.rl_training.LearningCurve as scorecard/*), the residual (policy observation and reward, the policy acting
# every policy_period env steps; the default expert fpgym.make_expert(env)), and a Monitor over the residual env, so
# that the zoo's ep_rew_mean / ep_len_mean are the residual reward and policy steps (the zoo's own Monitor, inside
# these wrappers, writes the env's reward per episode to 0.monitor.csv). VecNormalize normalises observations
# only (the residual features are in SI units). PUMA ids: with the wrist F/T sensor, as train.py's runs.
# n_timesteps counts policy steps (10 env steps each).
# Every setting below is a copy of the one defaults table, fpgym.residual.defaults (tests/residual/test_residual_space.py
# fails where a file and the table disagree). IRB140 ids: train.py's defaults for the 33 Hz link: the residual acts
# at every link period in the expert's own terms (space "task": corrections of its force set point, position,
# orientation and gains, docs/residual.md), at half that space's default authority, with a residual reward whose
# force scale is 0.05 N, 20 000 policy steps, one gradient step per transition, learning after 1 000 steps.

fpgym/PumaPolish-v0: &puma
  n_timesteps: 40000
  policy: MlpPolicy
  n_envs: 1
  env_kwargs:
    wrist_sensor: True
    randomize: train
  env_wrapper:
    - fpgym.wrappers.Scorecard
    - fpgym.wrappers.Residual:
        scale: 0.03
        policy_period: 10
    - stable_baselines3.common.monitor.Monitor
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  train_freq: 8
  gradient_steps: 1
  gamma: 0.98
  policy_kwargs: "dict(net_arch=[128, 128])"
  callback:
    - fpgym.learn.rl_training.LearningCurve:
        eval_freq: 5000

fpgym/PumaDeburr-v0: *puma
fpgym/PumaInsert-v0: *puma
fpgym/PumaCurved-v0: *puma
fpgym/PumaPolish-v1: *puma
fpgym/PumaDeburr-v1: *puma
fpgym/PumaInsert-v1: *puma
fpgym/PumaCurved-v1: *puma

fpgym/Irb140Polish-v0: &irb140
  <<: *puma
  env_kwargs:
    randomize: train
  env_wrapper:
    - fpgym.wrappers.Scorecard
    - fpgym.wrappers.Residual:
        space: task
        scale: 0.5
        policy_period: 1
        weights:
          force_scale_n: 0.05
    - stable_baselines3.common.monitor.Monitor
  n_timesteps: 20000
  learning_starts: 1000
  train_freq: 1

fpgym/Irb140Deburr-v0: *irb140
fpgym/Irb140Insert-v0: *irb140
fpgym/Irb140Curved-v0: *irb140
fpgym/Irb140Polish-v1: *irb140
fpgym/Irb140Deburr-v1: *irb140
fpgym/Irb140Insert-v1: *irb140
fpgym/Irb140Curved-v1: *irb140
