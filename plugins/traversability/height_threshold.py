"""Plugin module `height_threshold` (placeholder: not implemented yet; registers nothing)."""
