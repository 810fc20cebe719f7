tree: t
root:
  type: drive
  name: Go
  params: {speed: 1.0, mode: c}
