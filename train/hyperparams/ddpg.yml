# DDPG hyperparameters, rl-zoo style: entries named "domain/task" are that task's defaults ("default" for any
# other task); other entries are named configurations, selected with --config NAME. Keys: train/config.py.

default: &ddpg_default
  # A run that learns on a laptop: larger learning rates and batch than the papers, short runs.
  n_timesteps: 50000
  learning_rate: 1.0e-3
  critic_learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  net_arch: 256-256
  activation: relu
  noise: {type: normal, sigma: 0.1}
  eval_freq: 5000
  eval_episodes: 3
  checkpoint_freq: 10000

seafloor_following/fast:
  <<: *ddpg_default
  n_timesteps: 60000

seafloor_following/paper:
  <<: *ddpg_default
  n_timesteps: 30000
  eval_freq: 3000

# Paper 001, Table 1 (MATLAB rlDDPGAgent): critic lr 1e-3, actor lr 1e-4, L2 1e-4 on both, tau 1e-3, target
# update every step, batch 64, buffer 1e6, gamma 0.99; OU noise with variance 0.3 x action range, mean
# attraction 0.15, mean 0, decay 1e-6 per step; ReLU MLPs, tanh-bounded actor. The paper studies the
# architectures 64-64, 400-300, 256-256 and 100-50-25 (--arch); 400-300 is its first-listed default here.
paper001-ddpg:
  n_timesteps: 300000
  learning_rate: 1.0e-4
  critic_learning_rate: 1.0e-3
  weight_decay: 1.0e-4
  tau: 0.001
  batch_size: 64
  buffer_size: 1000000
  learning_starts: 64
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  net_arch: 400-300
  activation: relu
  # sigma and sigma_min are fractions of the action range; the sample time dt is the control step. The paper
  # gives no floor for the decayed sigma: 0.02 of the range keeps a little exploration.
  noise: {type: decaying_ou, sigma: 0.3, theta: 0.15, decay: 1.0e-6, sigma_min: 0.02}
  # Ours, not the paper's: evaluate every 6000 steps on 3 held-out episodes, keep the model that best meets the
  # criterion (ours, from the paper's bonus bands; then return) and stop once all 3 meet it (the paper stops at its
  # reward threshold, which its own reward cannot reach: docs/results/paper001.md).
  eval_freq: 6000
  eval_episodes: 3
  stop_on_success: true
  checkpoint_freq: 6000

# Paper 000 (Fang et al. 2022) trains DDPG in Gazebo; its text (abstract and introduction here) gives no
# hyperparameter table. Measured (eca_a9/posture, seed 0, 100k steps / 32 min): the DDPG defaults of Lillicrap et
# al. (2016) it cites (actor 1e-4, critic 1e-3, L2 1e-4, tau 1e-3, batch 64, OU sigma 0.1, raw observations)
# did not learn: evaluation return flat at 150-213 of PID's 567, mean attitude error 84 deg against PID's 3.9.
# The observations are in physical units (rotor speed up to 1500 rad/s, depth 50 m, errors in m), so these
# normalise them (running mean / std; rewards as they are) and use the faster rl-zoo settings: lr 1e-3 for
# both, tau 5e-3, Gaussian noise 0.1 of the action range; batch 64 and 400-300 ReLU as Lillicrap (batch 256
# ran at a third of the steps per second on one core: 21 against ~55).
paper000-ddpg:
  n_timesteps: 200000
  learning_rate: 1.0e-3
  critic_learning_rate: 1.0e-3
  tau: 0.005
  batch_size: 64
  buffer_size: 1000000
  learning_starts: 1000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  net_arch: 400-300
  activation: relu
  normalize: {norm_obs: true, norm_reward: false}
  noise: {type: normal, sigma: 0.1}
  # validation episodes, the same at every evaluation: seeds 500000.. (the held-out seeds of the page are 400000..)
  eval_freq: 10000
  eval_episodes: 5
  eval_seed_start: 500000
  checkpoint_freq: 20000
