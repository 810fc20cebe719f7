tree: t
root:
  type: selector
  name: Mission
  memory: false
  children:
    - {type: succeed, name: Step}
    - type: sequence
      memory: true
      children:
        - {type: fail, name: Step}
