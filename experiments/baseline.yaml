experiment: baseline
description: >
  The baselines end to end on the default world's course: ground-truth SLAM and
  traversability (oracles, listed in summary.json), ace_max fusion, grid A*, pure pursuit,
  nearest-neighbour tracking. A bare `ace-bt run` runs this until the mission tree lands.
world: ../worlds/munich_mini.yaml
seeds: [0]
course: true
stages:
  slam: ground_truth
  traversability: ground_truth
  fusion: ace_max
  tracking: nearest_neighbour
  roadmap: null
  planner: grid_astar
  local: pure_pursuit
  exploration: null
params:
  # pure_pursuit ignores obstacles and cuts corners by its lookahead: plan with room for that
  grid_astar: {margin: 0.25}
