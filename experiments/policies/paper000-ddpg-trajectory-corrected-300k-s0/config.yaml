n_timesteps: 200000
learning_rate: 0.001
critic_learning_rate: 0.001
tau: 0.005
batch_size: 64
buffer_size: 1000000
learning_starts: 1000
gamma: 0.99
train_freq: 1
gradient_steps: 1
net_arch: 400-300
activation: relu
normalize:
  norm_obs: true
  norm_reward: false
noise:
  type: normal
  sigma: 0.1
eval_freq: 10000
eval_episodes: 5
eval_seed_start: 500000
checkpoint_freq: 20000
lib: sbx
task_kwargs:
  corrections:
  - fin_range
algo: ddpg
task: eca_a9/trajectory
config_source: ddpg.yml:paper000-ddpg
