tree: t
root:
  type: parallel
  name: Both
  children:
    - {type: succeed}
