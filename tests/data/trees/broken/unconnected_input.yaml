tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {type: produce, name: P, remap: {out: "{value}"}}
    - {type: consume, name: C, remap: {inp: "{valeu}"}}
