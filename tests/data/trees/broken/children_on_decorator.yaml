tree: t
root:
  type: retry
  name: Again
  params: {num_failures: 2}
  children:
    - {type: succeed}
