n_timesteps: 300000
learning_rate: 0.0003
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
normalize:
  norm_obs: true
  norm_reward: false
eval_freq: 10000
eval_episodes: 5
eval_seed_start: 500000
checkpoint_freq: 20000
lib: sbx
task_kwargs:
  corrections:
  - progress_reward
algo: sac
task: eca_a9/posture
config_source: sac.yml:paper000-sac
