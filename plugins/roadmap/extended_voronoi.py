"""Plugin module `extended_voronoi` (placeholder: not implemented yet; registers nothing)."""
