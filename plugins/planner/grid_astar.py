"""Plugin module `grid_astar` (placeholder: not implemented yet; registers nothing)."""
