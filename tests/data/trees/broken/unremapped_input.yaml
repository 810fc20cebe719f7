tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {type: consume, name: C}
