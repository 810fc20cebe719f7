tree: broken_inside
root:
  type: sequence
  name: Inner
  memory: true
  children:
    - {type: succeed}
    - type: drive
      name: Go
      params: {speed: 1.0, count: 1.5}
