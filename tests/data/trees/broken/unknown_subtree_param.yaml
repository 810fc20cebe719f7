tree: t
root:
  type: selector
  name: Mission
  memory: false
  children:
    - type: subtree
      file: subtrees/ask.yaml
      params: {max_peple: 2}
