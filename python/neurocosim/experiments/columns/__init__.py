"""columns studies."""
