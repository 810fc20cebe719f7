experiment: slam-comparison
description: >
  SLAM plugins on the default world's course (same planner and local stage):
  compare slam_ate_m, map_agreement and map_iou. `ace-bt sweep experiments/slam.yaml`.
world: ../worlds/munich_mini.yaml
seeds: [1, 2, 3]
course: true
stages:
  traversability: ace_neighbours
  fusion: ace_max
  roadmap: null
  planner: grid_astar
  local: pure_pursuit
  exploration: null
params:
  rbpf_grid: {particles: 30}
variants:
  - {name: rbpf-grid, stages: {slam: rbpf_grid}}
  # issue 4's 0.15 m on the recorded course is met by this setting (bench/bench_slam.py:
  # 0.113 m, filter seeds 0-9 0.113-0.141), not by the defaults (0.324 m; 0.156-0.334).
  # Replayed on the 36 course-check streams of bench/bench_slam_streams.py it beats the
  # defaults too (mean 0.154 m, max 0.245, against 0.195 and 0.595). Without heading_margin
  # three of those streams diverged (1.48-1.70 m), as did a live course check (munich_mini,
  # diffusion, seed 2); see rbpf_grid's docstring. Not yet the default: live, on the 8 course
  # checks where something had failed, all 8 reach the goal without collisions, but the mean
  # ATE is 0.262 m against the defaults' 0.216 (munich diffusion seeds 1, 4, 6: 0.33-0.47 m)
  - name: rbpf-grid-fine
    stages: {slam: rbpf_grid}
    params:
      rbpf_grid: {update_distance: 0.3, turn_bias_gain: 0.03, match_prior_theta: 0.01,
                  fault_margin: null, weigh_unseen_returns: true, heading_margin: 0.03}
  - {name: odometry-only, stages: {slam: odometry_only}}
  - {name: ground-truth, stages: {slam: ground_truth}}
