tree: t
root:
  type: retry
  name: Again
  child: {type: succeed}
