"""The `lmp` policy type: Play-LMP."""
