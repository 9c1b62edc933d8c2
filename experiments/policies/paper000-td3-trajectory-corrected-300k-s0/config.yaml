n_timesteps: 300000
learning_rate: 0.001
critic_learning_rate: 0.001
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
algo: td3
task: eca_a9/trajectory
config_source: td3.yml:paper000-td3
