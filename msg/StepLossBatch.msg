# The policy's per-step loss on the action it took, for every live episode of a step.
std_msgs/Header header     # the ObservationBatch's the losses are of
uint32 rollout_id
uint32 step
uint32[] episode_ids
float64[] losses
uint32 action_dim          # the actions the losses are of (the failure monitor records them)
float64[] actions          # row-major (B, action_dim)
