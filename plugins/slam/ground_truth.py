"""Plugin module `ground_truth_slam` (placeholder: not implemented yet; registers nothing)."""
