experiment: planner-comparison
description: >
  The global planners on the default world's course, on identical perception (ground-truth
  SLAM and traversability, so only the planner differs). `ace-bt sweep experiments/planners.yaml`.
world: ../worlds/munich_mini.yaml
seeds: [1, 2, 3]
course: true
stages:
  slam: ground_truth
  traversability: ground_truth
  fusion: ace_max
  local: dynamic_window
variants:
  - {name: grid-astar, stages: {planner: grid_astar, roadmap: null}}
  - {name: vis-vor, stages: {planner: visibility_voronoi, roadmap: extended_voronoi}}
  - {name: diffusion, stages: {planner: diffusion, roadmap: null}}
