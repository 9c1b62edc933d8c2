# Paper 001 (DDPG seafloor following with the NPS AUV): the four actor/critic architectures it studies, trained
# with the same hyperparameters (Table 1: configuration paper001-ddpg), three seeds each, every trial evaluated on
# the same 20 held-out seeds. `auv-mujoco reproduce paper001` runs it and writes the results page; alone:
#   auv-mujoco sweep experiments/sweeps/paper001-architectures.yaml [--backend ray --address HOST:PORT] [--quick]
name: paper001-architectures
# The 0.1 s control step: the one on which paper001-ddpg reached the criterion within an hour (see
# experiments/policies/paper001-ddpg-100-50-25-fast-s3); the 1 s step of the paper got to 0.53 of it.
task: seafloor_following/fast
algo: ddpg
config: paper001-ddpg

# --set overrides for every trial (none: Table 1 as it is).
set: {}

# What varies: the cartesian product of these lists ("arch" or any --set key, e.g. noise.sigma: [0.2, 0.3]).
grid:
  arch: [64-64, 400-300, 256-256, 100-50-25]

seeds: [0, 1, 2]

# Per trial: environment steps (the configuration's n_timesteps), an optional wall-clock cap, environments.
# 12 trials on 2 workers in 6 rounds of at most 15 minutes plus ~2 minutes of held-out evaluation: under 2 hours
# on 2 cores (the whole reproduction fits the 3 hours with room). Measured: 52k-90k steps in 15 min
# (400-300 slowest, 64-64 fastest), so the 300k steps would take 50-87 min a trial.
budget:
  timesteps: 300000
  max_minutes: 15
  n_envs: 1

# Held-out evaluation of each trial's best model: episodes with seeds seed_start .. seed_start + episodes - 1
# (training uses the seeds above and the runner selects its best model on 10000 + seed).
evaluation:
  episodes: 10
  seed_start: 100000

# "Best so far" and the ranking; report.metrics are summarised per setting and plotted (the paper compares
# tracking errors and the smoothness of the stern-plane command).
metric: paper001_criterion_fraction
mode: max
report:
  metrics: [return, altitude_error_mse, pitch_error_mse, paper001_criterion_fraction,
            stern_planes_mse_to_smooth, stern_planes_high_freq_power_fraction]

# A trial whose worker dies is restarted from its last checkpoint up to this many times.
retries: 2
# CPUs each trial takes on a Ray cluster.
resources:
  cpus: 1

# --quick: the same grid, one seed, in minutes (300 steps, 20 s training episodes, one 120 s evaluation episode).
quick:
  seeds: [0]
  budget: {timesteps: 300}
  evaluation: {episodes: 1, task_kwargs: {time_limit: 120}}
  set: {task_kwargs.time_limit: 20, eval_episodes: 1, learning_starts: 50}
