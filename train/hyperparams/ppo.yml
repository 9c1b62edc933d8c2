# PPO hyperparameters (rl-zoo style; see ddpg.yml for the layout).
default: &ppo_default
  n_timesteps: 200000
  learning_rate: 3.0e-4
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  net_arch: 128-128
  activation: tanh
  normalize: true
  eval_freq: 20000
  eval_episodes: 3
  checkpoint_freq: 20000

# Paper 002, Table V: lr 1e-5 for actor and critic, clip 0.2, gamma 0.99, n_steps 1024, batch 256,
# tanh MLPs 128-128-64.
paper002-ppo:
  n_timesteps: 1000000
  learning_rate: 1.0e-5
  clip_range: 0.2
  gamma: 0.99
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gae_lambda: 0.95
  net_arch: 128-128-64
  activation: tanh
  # 5 evaluation courses of up to 4000 steps cost as much as 20000 training steps: every 100000 keeps them ~1/6
  eval_freq: 100000
  eval_episodes: 5
  checkpoint_freq: 50000
