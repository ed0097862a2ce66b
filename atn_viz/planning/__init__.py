"""The speed planner and the design advice built on it (docs/planning.md)."""
