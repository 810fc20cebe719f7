"""Plugin module `ace_max` (placeholder: not implemented yet; registers nothing)."""
