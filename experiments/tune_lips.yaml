experiment: tune_lips
description: >
  Tuning check for ace_neighbours' step lips (issue 14 item 5): the course with SPEC's default
  plugins, lips on (the default) and off (lip_dz .inf), in generated TUNING cities (seeds 6-10:
  inside the 0-999 tuning range, not the held-out 100000+). Curb contacts are `collisions`;
  success is judged on the truth. Run with
  `ace-bt sweep experiments/tune_lips.yaml --workers 2 --out DIR`.
world:
  - {generate: {seed: 6}}
  - {generate: {seed: 7}}
  - {generate: {seed: 8}}
  - {generate: {seed: 9}}
  - {generate: {seed: 10}}
seeds: [1]
course: true
time_limit_s: 900
variants:
  - {name: lips}
  - {name: no-lips, params: {ace_neighbours: {lip_dz: .inf}}}
