experiment: shipped-course
description: >
  The held-out check's side-by-side: the same variants as experiments/unseen.yaml on the
  shipped worlds the defaults were tuned on (munich_mini, narrow), seeds 1-6 (the course
  check's 36 runs). Run with bench/bench_unseen.py.
world: [../worlds/munich_mini.yaml, ../worlds/narrow.yaml]
seeds: [1, 2, 3, 4, 5, 6]
course: true
time_limit_s: 900
params:
  # as experiments/course_check.yaml: grid_astar keeps clearance where space allows
  grid_astar: {clearance_weight: 1.0}
variants:
  - {name: defaults}
  - {name: diffusion, stages: {planner: diffusion, roadmap: null}}
  - {name: grid-astar, stages: {planner: grid_astar, roadmap: null}}
