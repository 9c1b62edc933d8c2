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

# Paper 000's comparison (docs/results/paper000.md): paper000-ddpg's 400-300 ReLU network and observation
# normalisation (ddpg.yml), PPO's usual settings (Schulman et al. 2017; rl-zoo's MuJoCo entries): 2048 steps per
# rollout over the batched worlds (n_steps per world: 256 with 8 worlds), minibatch 64, 10 epochs, lr 3e-4, clip 0.2,
# GAE 0.95. On-policy: 1M steps, against 300k for the off-policy algorithms.
paper000-ppo:
  n_timesteps: 1000000
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  net_arch: 400-300
  activation: relu
  normalize: {norm_obs: true, norm_reward: false}
  eval_freq: 20000
  eval_episodes: 5
  eval_seed_start: 500000
  checkpoint_freq: 50000
