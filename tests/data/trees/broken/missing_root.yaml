tree: t
