# TD3 hyperparameters (rl-zoo style; see ddpg.yml for the layout).
default: &td3_default
  n_timesteps: 50000
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  net_arch: 256-256
  activation: relu
  noise: {type: normal, sigma: 0.1}
  eval_freq: 5000
  eval_episodes: 3
  checkpoint_freq: 10000

seafloor_following/fast:
  <<: *td3_default
  n_timesteps: 60000
