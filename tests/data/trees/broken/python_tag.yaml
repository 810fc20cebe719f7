tree: t
root:
  type: succeed
  name: !!python/object/apply:os.system ["echo hacked"]
