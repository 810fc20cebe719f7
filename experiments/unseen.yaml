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
  - {generate: {seed: 100000}}
  - {generate: {seed: 100001}}
  - {generate: {seed: 100002}}
  - {generate: {seed: 100003}}
  - {generate: {seed: 100004}}
  - {generate: {seed: 100005}}
  - {generate: {seed: 100006}}
  - {generate: {seed: 100007}}
  - {generate: {seed: 100008}}
  - {generate: {seed: 100009}}
  - {generate: {seed: 100010}}
  - {generate: {seed: 100011}}
  - {generate: {seed: 100012}}
  - {generate: {seed: 100013}}
  - {generate: {seed: 100014}}
  - {generate: {seed: 100015}}
  - {generate: {seed: 100016}}
  - {generate: {seed: 100017}}
  - {generate: {seed: 100018}}
  - {generate: {seed: 100019}}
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
