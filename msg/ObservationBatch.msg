# One lock-step of a batched rollout: the observations of every live episode.
std_msgs/Header header     # stamp: when sim_bridge sent the step
uint32 rollout_id
uint32 step
string controller          # "policy" or "expert": who must answer with an ActionBatch
string purpose             # screening, heldout, solvability, demonstration
uint32[] episode_ids       # live episodes, in batch order
uint32 state_dim
float32[] state            # row-major (B, state_dim); empty for image observations
sensor_msgs/Image[] images # one rgb8 frame per live episode for image observations
uint32 privileged_dim
float64[] privileged       # row-major (B, privileged_dim): the task's privileged state (anchor)
