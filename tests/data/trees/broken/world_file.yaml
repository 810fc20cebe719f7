world: munich-mini
bounds: [0, 0, 10, 10]
