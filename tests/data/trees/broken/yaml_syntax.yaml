tree: t
root:
  type: sequence
   memory: true
