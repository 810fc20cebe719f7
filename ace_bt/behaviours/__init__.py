"""Plugin module `behaviours` (placeholder: not implemented yet; registers nothing)."""
