"""Navigation behaviours: following the course, navigation conditions (placeholder)."""

BEHAVIOURS: list[type] = []
