experiment: unseen
description: >
  The held-out check (issue 13): the course with SPEC's default plugins (variant "defaults":
  visibility_voronoi + extended_voronoi, dynamic_window, rbpf_grid, ace_neighbours, ace_max,
  nearest_neighbour) and with the diffusion and grid_astar planners, in the 20 generated cities
  of seeds 100000-100019 with the generator's defaults. These seeds are HELD OUT: never tune on
  them (tune on seeds 0-999 and the shipped worlds). Success is judged on the truth
  (goal_distance_m <= 1 m). Run with bench/bench_unseen.py (prints every city), or
  `ace-bt sweep experiments/unseen.yaml --workers 2`.
world:
  - {generate: {blocks: [3, 3], seed: 100000}}
  - {generate: {blocks: [3, 3], seed: 100001}}
  - {generate: {blocks: [3, 3], seed: 100002}}
  - {generate: {blocks: [3, 3], seed: 100003}}
  - {generate: {blocks: [3, 3], seed: 100004}}
  - {generate: {blocks: [3, 3], seed: 100005}}
  - {generate: {blocks: [3, 3], seed: 100006}}
  - {generate: {blocks: [3, 3], seed: 100007}}
  - {generate: {blocks: [3, 3], seed: 100008}}
  - {generate: {blocks: [3, 3], seed: 100009}}
  - {generate: {blocks: [3, 3], seed: 100010}}
  - {generate: {blocks: [3, 3], seed: 100011}}
  - {generate: {blocks: [3, 3], seed: 100012}}
  - {generate: {blocks: [3, 3], seed: 100013}}
  - {generate: {blocks: [3, 3], seed: 100014}}
  - {generate: {blocks: [3, 3], seed: 100015}}
  - {generate: {blocks: [3, 3], seed: 100016}}
  - {generate: {blocks: [3, 3], seed: 100017}}
  - {generate: {blocks: [3, 3], seed: 100018}}
  - {generate: {blocks: [3, 3], seed: 100019}}
seeds: [1]
course: true
time_limit_s: 900
params:
  # as experiments/course_check.yaml: grid_astar keeps clearance where space allows
  grid_astar: {clearance_weight: 1.0}
variants:
  - {name: defaults}
  - {name: diffusion, stages: {planner: diffusion, roadmap: null}}
  - {name: grid-astar, stages: {planner: grid_astar, roadmap: null}}
