experiment: course-check
description: >
  Issue 5's mission-free check: the course on the default and narrow worlds with each global
  planner and dynamic_window, on the default perception stages (rbpf_grid, ace_neighbours,
  ace_max, nearest_neighbour). `ace-bt run --course --experiment experiments/course_check.yaml
  --world worlds/narrow.yaml --variant diffusion`.
world: ../worlds/munich_mini.yaml
seeds: [1]
course: true
stages:
  local: dynamic_window
params:
  # grid_astar's default is the textbook A* that hugs the inflation (the baseline of
  # experiments/baseline.yaml and bench/bench_planner.py); here it keeps clearance where space
  # allows, or dynamic_window cannot follow it through 1.2 m gaps (narrow world)
  grid_astar: {clearance_weight: 1.0}
variants:
  - {name: vis-vor, stages: {planner: visibility_voronoi, roadmap: extended_voronoi}}
  - {name: diffusion, stages: {planner: diffusion, roadmap: null}}
  - {name: grid-astar, stages: {planner: grid_astar, roadmap: null}}
