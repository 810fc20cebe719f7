tree: [a, b]
root: {type: succeed}
