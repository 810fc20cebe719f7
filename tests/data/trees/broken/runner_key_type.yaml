tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - {type: say, name: Speak, remap: {text: "{/time}"}}
