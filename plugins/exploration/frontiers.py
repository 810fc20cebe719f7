"""Plugin module `frontiers` (placeholder: not implemented yet; registers nothing)."""
