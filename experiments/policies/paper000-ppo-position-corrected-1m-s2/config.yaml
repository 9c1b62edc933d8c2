n_timesteps: 1000000
learning_rate: 0.0003
n_steps: 256
batch_size: 64
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
net_arch: 400-300
activation: relu
normalize:
  norm_obs: true
  norm_reward: false
eval_freq: 20000
eval_episodes: 5
eval_seed_start: 500000
checkpoint_freq: 50000
task_kwargs:
  corrections:
  - arrival_bonus
algo: ppo
task: eca_a9/position
config_source: ppo.yml:paper000-ppo
