"""The `mtbc` policy type: Multitask BC."""
