# SAC hyperparameters (rl-zoo style; see ddpg.yml for the layout).
default: &sac_default
  n_timesteps: 50000
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  net_arch: 256-256
  activation: relu
  eval_freq: 5000
  eval_episodes: 3
  checkpoint_freq: 10000
