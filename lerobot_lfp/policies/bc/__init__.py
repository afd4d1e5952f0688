"""The `bc` policy type: BC."""
