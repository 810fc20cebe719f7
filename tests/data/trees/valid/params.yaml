tree: params
params: {speed: 0.5}
root: {type: drive, name: Go, params: {speed: "$speed", label: "$$speed"}}
