experiment: traversability-comparison
description: >
  ace_neighbours (ALGORITHMS §2) against the naive height_threshold, each with and without the
  LMS400 shaking SPEC models (pitch 1°·sin(2π·1 Hz·t) plus σ 0.05° per scan), on the default
  world's course with every other stage at its default. Compare trav_accuracy (level, curb,
  ramp points classified as the simulator's truth says) beside success and collisions.
  `ace-bt sweep experiments/traversability.yaml`; bench/results.py runs the same variants on
  the shipped worlds and the held-out cities (docs/results/traversability.md).
world: ../worlds/munich_mini.yaml
seeds: [1, 2, 3]
course: true
variants:
  - {name: ace-neighbours, stages: {traversability: ace_neighbours}, shaking: false}
  - {name: ace-neighbours-shaking, stages: {traversability: ace_neighbours}, shaking: true}
  - {name: height-threshold, stages: {traversability: height_threshold}, shaking: false}
  - {name: height-threshold-shaking, stages: {traversability: height_threshold}, shaking: true}
