tree: t
params: {speed: 0.5}
root:
  type: drive
  name: Go
  params: {speed: "$sped"}
