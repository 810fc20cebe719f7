tree: cycle_c
root:
  type: sequence
  name: C
  memory: true
  children:
    - {type: subtree, file: ../include_cycle.yaml}
