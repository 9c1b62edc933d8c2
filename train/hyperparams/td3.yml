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

# Paper 000's comparison (docs/results/paper000.md): paper000-ddpg's network, learning rates, batch, buffer, noise,
# observation normalisation and validation episodes (ddpg.yml), with TD3's own twin critics, actor updated every
# second step and smoothed targets (Fujimoto et al. 2018: target noise 0.2, clipped at 0.5).
paper000-td3:
  n_timesteps: 300000
  learning_rate: 1.0e-3
  critic_learning_rate: 1.0e-3
  tau: 0.005
  batch_size: 64
  buffer_size: 1000000
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  net_arch: 400-300
  activation: relu
  normalize: {norm_obs: true, norm_reward: false}
  noise: {type: normal, sigma: 0.1}
  eval_freq: 10000
  eval_episodes: 5
  eval_seed_start: 500000
  checkpoint_freq: 20000
