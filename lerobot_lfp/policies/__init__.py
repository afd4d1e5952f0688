"""Policies of Learning Latent Plans from Play: Play-LMP, Play-GCBC and the BC / multi-task BC baselines."""
