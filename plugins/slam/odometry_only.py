"""Plugin module `odometry_only` (placeholder: not implemented yet; registers nothing)."""
