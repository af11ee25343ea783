# One cluster of failures (eq:kstar) with what prioritisation needs.
uint32 mode_index
uint32[] member_indices    # indices into the round's failure list
uint32[] member_episode_ids
float64[] centroid         # mean descriptor in task space
float64[] standardized_centroid
float64 mean_peak_loss     # severity, L_C
float64 adjusted_severity  # memory-adjusted severity, L^M_C
uint32 representative_index
uint32 representative_episode_id
string label               # majority root-cause label; empty when unlabelled
