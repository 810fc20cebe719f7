tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {name: Lost, params: {}}
