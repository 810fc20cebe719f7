tree: t
root:
  type: parallel
  name: Both
  policy: success_on_al
  children:
    - {type: succeed}
