"""Plugin module `nearest_neighbour` (placeholder: not implemented yet; registers nothing)."""
