"""Plugin module `rbpf_grid` (placeholder: not implemented yet; registers nothing)."""
