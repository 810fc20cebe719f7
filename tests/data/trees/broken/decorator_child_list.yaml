tree: t
root:
  type: inverter
  name: Not
  child:
    - {type: succeed}
    - {type: fail}
