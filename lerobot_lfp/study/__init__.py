"""`lerobot-lfp reproduce`: the paper's study (play vs demos, LMP/GCBC/BC/MTBC, robustness, ablation, maps)."""
