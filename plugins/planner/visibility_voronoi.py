"""Plugin module `visibility_voronoi` (placeholder: not implemented yet; registers nothing)."""
