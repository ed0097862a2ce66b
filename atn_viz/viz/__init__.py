"""Views of results: rerun recordings, figures, viser scene pieces."""
