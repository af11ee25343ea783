"""Algorithm 1 in one process: rollouts, the acquisition method, the expert, refits."""
