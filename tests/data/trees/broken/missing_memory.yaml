tree: t
root:
  type: sequence
  name: Mission
  children:
    - {type: succeed}
