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
  # the defaults before 2026-12-14 (0.5 m updates, softer heading pull, the override on): on
  # the recorded course 0.324 m (filter seeds 0-9: 0.156-0.334) against the defaults' 0.113 m
  # (0.113-0.141); see rbpf_grid's docstring and bench/bench_slam.py
  - name: rbpf-grid-coarse
    stages: {slam: rbpf_grid}
    params:
      rbpf_grid: {update_distance: 0.5, turn_bias_gain: 0.05, match_prior_theta: 0.05,
                  fault_margin: 0.05, weigh_unseen_returns: false, heading_margin: 0.0}
  # every particle fitted to its own map and drawn from the fit's Gaussian, weighed by the
  # tempered per-beam likelihood (issue 14; see rbpf_grid's docstring for its figures)
  - name: rbpf-grid-improved
    stages: {slam: rbpf_grid}
    params:
      rbpf_grid: {proposal: improved}
  - {name: odometry-only, stages: {slam: odometry_only}}
  - {name: ground-truth, stages: {slam: ground_truth}}
