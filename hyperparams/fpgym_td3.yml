# RL Baselines3 Zoo hyperparameters: residual TD3 over each fpgym id's expert, with the settings of
# fpgym.learn.rl_training.TrainConfig (train.py --algo td3: Gaussian action noise 0.1). See fpgym_sac.yml for the
# wrappers and the commands, the fpgym.learn.zoo hook and the IRB140 settings (--algo td3 -conf hyperparams/fpgym_td3.yml).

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
  noise_type: normal
  noise_std: 0.1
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
