"""Plugin module `pure_pursuit` (placeholder: not implemented yet; registers nothing)."""
