# Paper 001 (DDPG seafloor following with the NPS AUV): the four actor/critic architectures it studies, trained
# with the same hyperparameters (Table 1: configuration paper001-ddpg), five seeds each, every trial evaluated on
# the same 10 held-out seeds. `auv-mujoco reproduce paper001` runs it and writes the results page; alone:
#   auv-mujoco sweep experiments/sweeps/paper001-architectures.yaml [--backend ray --address HOST:PORT] [--quick]
name: paper001-architectures
# The 0.1 s control step: the one on which paper001-ddpg reached the criterion within an hour (see
# experiments/policies/paper001-ddpg-100-50-25-fast-s3); the 1 s step of the paper got to 0.53 of it.
task: seafloor_following/fast
algo: ddpg
config: paper001-ddpg

# --set overrides for every trial: Table 1 as it is, learned with sbx-rl (JAX; benchmarks/bench_learners.json: 7.3x
# SB3's DDPG on 8 batched worlds at the same one update per transition).
set: {lib: sbx}

# What varies: the cartesian product of these lists ("arch" or any --set key, e.g. noise.sigma: [0.2, 0.3]).
grid:
  arch: [64-64, 400-300, 256-256, 100-50-25]

# Five seeds: the 64-64 against 400-300 permutation test can reach p < 0.05 only with five a side (C(10,5) = 252
# splits: the most extreme, one-sided, is p = 1/252; with three a side it is 1/20). Ten apart: a trial's 8 worlds
# train on the episodes of seeds s .. s + 7, so no two trials share a training episode.
seeds: [0, 10, 20, 30, 40]

# Per trial: environment steps, to the criterion (the runner's stop_on_success) or the paper's 300k; no wall-clock
# cap (a cap cuts runs short on a loaded machine). 8 batched worlds, 8 updates per rollout step (one per transition).
# Measured alone here: 400-300 about 260 steps/s with its evaluations, so up to 20 min a trial.
budget:
  timesteps: 300000
  max_minutes: null
  n_envs: 8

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
