experiment: mission_munich_mini
description: >
  The bare run's figures (issue 15, item 6): trees/ace_mission.yaml on munich_mini with SPEC's
  default plugins, seeds 0-9. The goal: at least 9 of 10 with truth-checked success, every
  crossing led, carriageway_unled_s 0, 4-10 people addressed, 0 collisions.
  `ace-bt sweep experiments/mission_munich_mini.yaml --workers 1`.
tree: ../trees/ace_mission.yaml
world: ../worlds/munich_mini.yaml
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
time_limit_s: 900
variants:
  - {name: defaults}
  - {name: reclaim, params: {ace_neighbours: {reclaim_dz: 0.025, remembered_dz: 0.025}}}
