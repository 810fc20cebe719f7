tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {type: produce, name: Clock, remap: {out: "{/time}"}}
