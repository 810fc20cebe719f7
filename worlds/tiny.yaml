# A crossroads in a 40 m square, for tests: four raised sidewalk blocks (0.12 m) with curbs,
# one crossing (a pair of ramps and a crosswalk) over the west arm, a bench, a car, a pole,
# a standing pedestrian with a script and a walking one.
world: tiny
bounds: [0, 0, 40, 40]
areas:
  - {kind: street, height: 0.0, polygon: [[0, 0], [40, 0], [40, 40], [0, 40]]}
  - {kind: sidewalk, height: 0.12, polygon: [[0, 0], [16, 0], [16, 16], [0, 16]]}
  - {kind: sidewalk, height: 0.12, polygon: [[24, 0], [40, 0], [40, 16], [24, 16]]}
  - {kind: sidewalk, height: 0.12, polygon: [[0, 24], [16, 24], [16, 40], [0, 40]]}
  - {kind: sidewalk, height: 0.12, polygon: [[24, 24], [40, 24], [40, 40], [24, 40]]}
  - {kind: ramp, polygon: [[12.3, 14.8], [14.7, 14.8], [14.7, 16], [12.3, 16]], height: [0.0, 0.12], axis: [[13.5, 16], [13.5, 14.8]]}
  - {kind: ramp, polygon: [[12.3, 24], [14.7, 24], [14.7, 25.2], [12.3, 25.2]], height: [0.0, 0.12], axis: [[13.5, 24], [13.5, 25.2]]}
  - {kind: crosswalk, height: 0.0, polygon: [[12.3, 16], [14.7, 16], [14.7, 24], [12.3, 24]]}
obstacles:
  - {kind: building, polygon: [[0, 0], [12, 0], [12, 12], [0, 12]], z: [0, 12]}
  - {kind: building, polygon: [[28, 0], [40, 0], [40, 12], [28, 12]], z: [0, 9]}
  - {kind: building, polygon: [[0, 28], [12, 28], [12, 40], [0, 40]], z: [0, 15]}
  - {kind: building, polygon: [[28, 28], [40, 28], [40, 40], [28, 40]], z: [0, 10]}
  - {kind: bench, box: [8, 12.6, 1.6, 0.5, 0], z: [0.45, 0.9]}
  - {kind: pole, circle: [9, 15.5, 0.08], z: [0, 4]}
  - {kind: car, box: [6, 17.2, 4.2, 1.8, 0], z: [0.3, 1.5]}
intersections: {C: [20, 20], W: [2, 20], E: [38, 20], S: [20, 2], N: [20, 38]}
streets: [[C, W], [C, E], [C, S], [C, N]]
places: {Cafe: [26, 30]}
robot: {start: [4, 14, 0], goal: Cafe}
course: [[4, 14], [14, 14], [14, 4]]
pedestrians:
  - id: anna
    at: [15.2, 15.0]
    knows: true
    dialogue: tiny_anna.yaml
  - id: bob
    at: [26, 26]
    walk: {path: [[26, 26], [26, 14], [26, 26]], speed: 1.0, loop: true}
    knows: false
