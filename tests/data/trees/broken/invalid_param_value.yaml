tree: t
root:
  type: retry
  name: Again
  params: {num_failures: 0}
  child: {type: succeed}
