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
  # issue 4's 0.15 m on the recorded course (bench/bench_slam.py: 0.139 m, filter seeds 0-4
  # 0.116-0.142) is met by this setting, not by the defaults (0.324 m; 0.163-0.326); it is
  # not the default because in closed loop it failed where the defaults pass
  # (experiments/course_check.yaml, munich_mini, diffusion, seed 2: stuck after 3 curb hits,
  # ATE 2.1 m), and replayed on the 36 course-check streams of bench/bench_slam_streams.py its
  # median is lower (0.147 m against 0.167) but three streams diverge (1.48-1.70 m); see
  # rbpf_grid's docstring
  - name: rbpf-grid-fine
    stages: {slam: rbpf_grid}
    params:
      rbpf_grid: {update_distance: 0.3, turn_bias_gain: 0.03, match_prior_theta: 0.01,
                  fault_margin: null, weigh_unseen_returns: true}
  - {name: odometry-only, stages: {slam: odometry_only}}
  - {name: ground-truth, stages: {slam: ground_truth}}
