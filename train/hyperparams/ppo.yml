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
  # Checkpoints are selected on 20 validation courses (seeds 400000..400019), the same at every evaluation and
  # apart from the paper's 20 test courses (200000..) and the 100 held-out ones (300000..). Up to 4000 steps each:
  # one evaluation costs about 10 % of the 100000 training steps between two.
  eval_freq: 100000
  eval_episodes: 20
  eval_seed_start: 400000
  checkpoint_freq: 50000
