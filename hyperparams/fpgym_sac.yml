# RL Baselines3 Zoo hyperparameters: residual SAC over each fpgym id's expert, with the settings of
# fpgym.training.TrainConfig (what train.py uses). From the repository root:
#
#   python -m rl_zoo3.train --algo sac --env fpgym/PumaPolish-v0 --gym-packages fpgym.zoo \
#       -conf hyperparams/fpgym_sac.yml --seed 0 --num-threads 1 --eval-freq -1 -f logs
#   python -m fpgym.zoo logs/sac/fpgym-PumaPolish-v0_1 --out runs/zoo_sac   # run.json etc. for evaluate.py
#
# --gym-packages fpgym.zoo (rather than fpgym) also gives SAC/TD3 train.py's warm-up: a zero residual plus noise
# 0.1 for the first learning_starts policy steps instead of SB3's uniform actions (fpgym/zoo.py says why).
# The wrappers, innermost first: the scorecard (info["scorecard"] at the end of an episode, logged by
# fpgym.training.LearningCurve as scorecard/*), the residual (policy observation and reward, the policy acting
# every policy_period env steps; the default expert fpgym.make_expert(env)), and a Monitor over the residual env, so
# that the zoo's ep_rew_mean / ep_len_mean are the residual reward and policy steps (the zoo's own Monitor, inside
# these wrappers, writes the env's reward per episode to 0.monitor.csv). VecNormalize normalises observations
# only (the residual features are in SI units). PUMA ids: with the wrist F/T sensor, as train.py's runs.
# n_timesteps counts policy steps (10 env steps each).
# IRB140 ids: the residual acts every env step (the 33 Hz link) with scale 0.0003 of the joint half-ranges
# (≈ 1 mrad, ≈ 0.5 mm at the tool): scale 0.03, right for the PUMA's voltages, is far more than the IRB140 expert
# tolerates. Residual noise of 0.1 x scale (the warm-up's) leaves its Irb140Polish episodes successful at 0.0003
# and fails them at 0.003 (measured, seeds 0-3, train level). No learning result is claimed for these entries.

fpgym/PumaPolish-v0: &puma
  n_timesteps: 100000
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
    - fpgym.training.LearningCurve:
        eval_freq: 5000

fpgym/PumaDeburr-v0: *puma
fpgym/PumaInsert-v0: *puma

fpgym/Irb140Polish-v0: &irb140
  <<: *puma
  env_kwargs:
    randomize: train
  env_wrapper:
    - fpgym.wrappers.Scorecard
    - fpgym.wrappers.Residual:
        scale: 0.0003
        policy_period: 1
    - stable_baselines3.common.monitor.Monitor

fpgym/Irb140Deburr-v0: *irb140
fpgym/Irb140Insert-v0: *irb140
