"""common studies."""
