tree: t
root:
  type: inverter
  name: Not
  remap: {x: "{y}"}
  child: {type: succeed}
