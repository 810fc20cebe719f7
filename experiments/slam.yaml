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
  - {name: odometry-only, stages: {slam: odometry_only}}
  - {name: ground-truth, stages: {slam: ground_truth}}
