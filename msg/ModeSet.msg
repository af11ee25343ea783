# The partition of a round's failures, the target and its context set.
std_msgs/Header header
uint32 round_index
uint32 n_failures
uint32 k                   # number of modes
bool clustered             # false when N < 4 (singletons)
float64 silhouette         # mean silhouette of the chosen k; NaN when not clustered
uint32[] silhouette_k      # the k values swept
float64[] silhouette_scores
FailureMode[] modes
uint32 largest_mode_index  # C*
uint32 target_mode_index   # C_tgt (eq:target)
string target_reason       # why C_tgt: the rule's terms and the competing modes' scores
uint32[] context_indices   # S as failure indices, in context order
uint32[] context_episode_ids
uint32 descriptor_dim
float64[] standardized     # row-major (N, descriptor_dim): the clustering space
float64[] mean             # per-dimension standardisation
float64[] scale
