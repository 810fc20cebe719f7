tree: pair
params: {v: 1}
root:
  type: sequence
  name: Pair
  memory: false
  children:
    - {type: produce, name: Give, params: {value: "$v"}, remap: {out: "{out}"}}
    - {type: consume, name: Take, params: {expect: "$v"}, remap: {inp: "{out}"}}
    - {type: consume, name: Outside, remap: {inp: "{/made}"}}
    - {type: set_blackboard, name: Mark, params: {key: done, value: "$v"}}
