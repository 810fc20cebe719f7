tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {type: produce, name: P, remap: {out: "{/words}"}}
    - {type: say, name: S, remap: {text: "{/words}"}}
