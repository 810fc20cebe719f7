experiment: tune_course
description: >
  Tuning cities for the course (issue 14): SPEC's default plugins, the same without
  ace_neighbours' cross-scan lips (lip_reach ~0; item 5, a ramp's side edge met head-on along
  the sidewalk), and dynamic_window's cost_to_go design (item 3), in generated TUNING cities
  (seeds 11-20, inside the 0-999 tuning range, not the held-out 100000+), episode seeds 1
  and 2. Curb contacts are `collisions`; success is judged on the truth. Run with
  `ace-bt sweep experiments/tune_course.yaml --workers 2 --out DIR` (about 1 h on two cores).
world:
  - {generate: {seed: 11}}
  - {generate: {seed: 12}}
  - {generate: {seed: 13}}
  - {generate: {seed: 14}}
  - {generate: {seed: 15}}
  - {generate: {seed: 16}}
  - {generate: {seed: 17}}
  - {generate: {seed: 18}}
  - {generate: {seed: 19}}
  - {generate: {seed: 20}}
seeds: [1, 2]
course: true
time_limit_s: 900
variants:
  - {name: defaults}
  - {name: no-cross-lips, params: {ace_neighbours: {lip_reach: 1.0e-6}}}
  - {name: cost_to_go, params: {dynamic_window: {design: cost_to_go}}}
