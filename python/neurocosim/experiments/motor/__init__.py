"""motor studies."""
