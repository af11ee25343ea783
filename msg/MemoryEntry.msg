# One corrected mode in the cluster memory M (core.prioritize.MemoryEntry).
float64[] centroid       # the mode's task-space centroid
float64 mean_peak_loss
uint32 round_index       # the round that corrected it
