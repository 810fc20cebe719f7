tree: t
parms: {a: 1}
root: {type: succeed}
