"""What the ground says about a guideway: terrain, zones, columns, clearances (docs/site.md)."""
