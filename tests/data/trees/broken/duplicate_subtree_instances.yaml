tree: t
root:
  type: selector
  name: Mission
  memory: false
  children:
    - {type: subtree, file: subtrees/ask.yaml}
    - {type: subtree, file: subtrees/ask.yaml}
