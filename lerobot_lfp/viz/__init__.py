"""Pictures, videos and (later) rerun recordings of the playground."""
