"""Plugin module `lvd` (placeholder: not implemented yet; registers nothing)."""
