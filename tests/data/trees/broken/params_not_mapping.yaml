tree: t
root:
  type: drive
  name: Go
  params: [1.0]
