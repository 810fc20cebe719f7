world: t
bounds: [0, 0, 20, 20]
areas:
  - {kind: street, height: 0.0, polygon: [[0, 0], [20, 0], [20, 20], [0, 20]]}
  - {kind: sidewalk, height: 0.12, polygon: [[0, 0], [20, 0], [20, 8], [0, 8]]}
  - {kind: ramp, polygon: [[8, 6.8], [10, 6.8], [10, 8], [8, 8]], height: [0.0, 0.12], axis: [[9, 8], [9, 6.8]]}
obstacles:
  - {kind: building, polygon: [[0, 0], [20, 0], [20, 3], [0, 3]], z: [10, 0]}
  - {kind: car, box: [5, 10, 4.2, 1.8, 0], z: [0.3, 1.5]}
  - {kind: pole, circle: [15, 7.5, 0.08], z: [0, 4]}
intersections: {A: [2, 14], B: [18, 14]}
streets: [[A, B]]
places: {Home: [17, 5]}
robot: {start: [4, 5.5, 0], goal: Home}
pedestrians:
  - id: eve
    at: [12, 5]
    dialogue:
      answers:
        - {ask: direction, point_to: B, route: []}
