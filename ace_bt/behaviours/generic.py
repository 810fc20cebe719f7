"""Generic behaviours: blackboard checks and writes, timing on simulated time (placeholder)."""

BEHAVIOURS: list[type] = []
