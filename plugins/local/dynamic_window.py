"""Plugin module `dynamic_window` (placeholder: not implemented yet; registers nothing)."""
