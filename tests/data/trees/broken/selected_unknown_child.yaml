tree: t
root:
  type: parallel
  name: Both
  policy: success_on_selected
  selected: [Ok, Nope]
  children:
    - {type: succeed, name: Ok}
    - {type: running, name: Busy}
