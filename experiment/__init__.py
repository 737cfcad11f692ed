"""afford.experiment: the paper's experiment (Sec. III-A, Fig. 8) end to end in MuJoCo."""
