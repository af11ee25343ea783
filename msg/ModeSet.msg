# The partition of a round's failures, the target and its context set.
std_msgs/Header header
uint32 round_index
uint32 n_failures
uint32 k                   # number of modes
bool clustered             # false when N < 4 (singletons)
float64 silhouette         # mean silhouette of the chosen k; NaN when not clustered
FailureMode[] modes
uint32 largest_mode_index  # C*
uint32 target_mode_index   # C_tgt (eq:target)
uint32[] context_episode_ids
