tree: t
root:
  type: selector
  name: Mission
  memory: false
  children:
    - type: sequnce
      memory: true
      children: [{type: succeed}]
