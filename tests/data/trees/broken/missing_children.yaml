tree: t
root:
  type: selector
  name: Mission
  memory: false
