tree: t
root:
  type: selector
  name: Recover
  memory: false
  children:
    - {type: error_is, name: NoPath, params: {codes: [no_pth]}}
