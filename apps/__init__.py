"""Applications built from atn_viz pieces: the viser guideway editor."""
