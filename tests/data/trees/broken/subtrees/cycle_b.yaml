tree: cycle_b
root:
  type: sequence
  name: B
  memory: true
  children:
    - {type: subtree, file: cycle_c.yaml}
