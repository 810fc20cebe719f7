experiment: mission_cities
description: >
  The mission at scale (issue 15, item 8): trees/ace_mission.yaml with SPEC's default plugins
  in the 20 generated cities of seeds 200000-200019 (3 x 3 to 4 x 4 blocks), the goal 4-8
  intersections from the start, people who answer as a city's do (generate.knowledge: 80%
  know the next 1-3 intersections, 15% of them mislead, 10% refuse, 5% ignore, 5% walk away),
  time limit 1800 s. These seeds are HELD OUT: never tune on them. Success is judged on the
  truth (goal_distance_m <= 3 m). Run with bench/bench_mission.py (prints every city and the
  totals), or `ace-bt sweep experiments/mission_cities.yaml --workers 2`.
tree: ../trees/ace_mission.yaml
world:
  - {generate: {seed: 200000, blocks: [3, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200001, blocks: [3, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200002, blocks: [4, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200003, blocks: [4, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200004, blocks: [3, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200005, blocks: [3, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200006, blocks: [4, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200007, blocks: [4, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200008, blocks: [3, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200009, blocks: [3, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200010, blocks: [4, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200011, blocks: [4, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200012, blocks: [3, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200013, blocks: [3, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200014, blocks: [4, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200015, blocks: [4, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200016, blocks: [3, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200017, blocks: [3, 4], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200018, blocks: [4, 3], knowledge: true, goal_hops: [4, 8]}}
  - {generate: {seed: 200019, blocks: [4, 4], knowledge: true, goal_hops: [4, 8]}}
seeds: [1]
time_limit_s: 1800
variants:
  - {name: defaults}
