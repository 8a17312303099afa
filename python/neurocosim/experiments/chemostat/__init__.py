"""chemostat studies."""
