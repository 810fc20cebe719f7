tree: t
root:
  type: selector
  name: Mission
  memory: 1
  children:
    - {type: succeed}
