root: {type: succeed}
