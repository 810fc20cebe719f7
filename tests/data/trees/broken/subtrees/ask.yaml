tree: ask
params: {max_people: 3}
root:
  type: sequence
  name: Ask
  memory: true
  children:
    - {type: set_blackboard, params: {key: count, value: "$max_people"}}
    - {type: check_blackboard, params: {key: count, op: ">", value: 0}}
