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
variants:
  - {name: vis-vor, stages: {planner: visibility_voronoi, roadmap: extended_voronoi}}
  - {name: diffusion, stages: {planner: diffusion, roadmap: null}}
  - {name: grid-astar, stages: {planner: grid_astar, roadmap: null}}
