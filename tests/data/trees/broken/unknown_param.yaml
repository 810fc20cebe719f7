tree: t
root:
  type: sequence
  name: Mission
  memory: true
  children:
    - type: drive
      name: Go
      params:
        speed: 0.5
        cuont: 2
