"""Plugin module `ground_truth_traversability` (placeholder: registers nothing yet)."""
