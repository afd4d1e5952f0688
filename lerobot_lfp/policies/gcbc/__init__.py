"""The `gcbc` policy type: Play-GCBC."""
