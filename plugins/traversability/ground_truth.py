"""Plugin module `ground_truth_traversability` (placeholder: not implemented yet; registers nothing)."""
