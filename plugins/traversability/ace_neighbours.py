"""Plugin module `ace_neighbours` (placeholder: not implemented yet; registers nothing)."""
