tree: t
root:
  type: eternal_guard
  name: Guard
  child: {type: running}
