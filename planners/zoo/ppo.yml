# rl_zoo3 hyperparameters of PPO for the raltper_gym ids (the settings of the shipped agents:
# planners.rl.training.DEFAULT_HYPERPARAMETERS, the range observation in env_kwargs).
#   python -m rl_zoo3.train --algo ppo --env RaltperLane-v0 --gym-packages raltper_gym \
#       --conf-file planners/zoo/ppo.yml --seed 0 \
#       --eval-env-kwargs "config:dict(observation=dict(ranges=32, max_range=10.0, dynamic=True))"
# rl_zoo3 2.9 gives env_kwargs from this file to the training envs only: without
# --eval-env-kwargs (the entry's env_kwargs; planners.rl.zoo.zoo_eval_env_kwargs) or
# --eval-freq -1 its evaluation env lacks the range observation (KeyError: 'goal_ego').
# rl_zoo3 uses SB3's CombinedExtractor (unscaled keys), not planners.rl.features.
RaltperLane-v0:
  policy: 'MultiInputPolicy'
  n_envs: 8
  n_timesteps: !!float 1e6
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    config:
      observation: {ranges: 32, max_range: 10.0, dynamic: true}
  monitor_kwargs: "dict(info_keywords=('is_success', 'collision', 'cost'))"  # a tuple: Monitor needs one

RaltperOpenArea-v0:
  policy: 'MultiInputPolicy'
  n_envs: 8
  n_timesteps: !!float 1e6
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"
  env_kwargs:
    config:
      layout: random
      max_steps: 150
      observation: {ranges: 32, max_range: 6.0, dynamic: true}
  monitor_kwargs: "dict(info_keywords=('is_success', 'collision', 'cost'))"  # a tuple: Monitor needs one
