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

# Paper 000's comparison (docs/results/paper000.md): paper000-ddpg's network, batch, buffer, observation
# normalisation and validation episodes (ddpg.yml), with SAC's own stochastic actor, twin critics and learned
# entropy coefficient (Haarnoja et al. 2018: learning rate 3e-4, target entropy -dim(A)). Batch 64 as DDPG's:
# 256 ran at 116 env steps/s here, against ~400 for DDPG at 64 (sbx, 8 worlds).
paper000-sac:
  n_timesteps: 300000
  learning_rate: 3.0e-4
  tau: 0.005
  batch_size: 64
  buffer_size: 1000000
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  net_arch: 400-300
  activation: relu
  normalize: {norm_obs: true, norm_reward: false}
  eval_freq: 10000
  eval_episodes: 5
  eval_seed_start: 500000
  checkpoint_freq: 20000
