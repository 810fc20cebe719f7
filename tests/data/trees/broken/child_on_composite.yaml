tree: t
root:
  type: sequence
  name: Mission
  memory: true
  child: {type: succeed}
