# Paper 001 on the paper's own plant and step: MSS npsauv.m's rigid-body form (seafloor_following/paper_mss, the
# heave Coriolis sign of MSS) at the 1 s control step of the paper, for the architecture that did best in
# paper001-architectures.yaml by the rule of its page: the most seeds at our criterion, then the fewest median steps
# to it (400-300: 3 of 5 seeds, at 120k, 144k and 174k steps). The same configuration, learner, budget and held-out
# seeds as that study, so its rows compare with the 400-300 rows there (0.1 s step, standard form).
#   auv-mujoco sweep experiments/sweeps/paper001-mss-form.yaml --out results/paper001/sweep_mss [--quick]
name: paper001-mss-form
task: seafloor_following/paper_mss
algo: ddpg
config: paper001-ddpg
set: {lib: sbx}

grid:
  arch: [400-300]

# Three seeds, the ones the architecture study started with (ten apart: no two trials share a training episode).
seeds: [0, 10, 20]

# 300k environment steps (at 1 s, 500 training episodes of 600 s), to the criterion or the budget; no wall-clock cap.
budget:
  timesteps: 300000
  max_minutes: null
  n_envs: 8

evaluation:
  episodes: 10
  seed_start: 100000

metric: paper001_criterion_fraction
mode: max
report:
  metrics: [return, altitude_error_mse, pitch_error_mse, paper001_criterion_fraction,
            stern_planes_mse_to_smooth, stern_planes_high_freq_power_fraction]

retries: 2
resources:
  cpus: 1

quick:
  seeds: [0]
  budget: {timesteps: 300}
  evaluation: {episodes: 1, task_kwargs: {time_limit: 120}}
  set: {task_kwargs.time_limit: 20, eval_episodes: 1, learning_starts: 50}
