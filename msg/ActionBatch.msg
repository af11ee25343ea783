# The controller's answer to one ObservationBatch.
std_msgs/Header header     # the ObservationBatch's it answers (a person's: when they acted)
uint32 rollout_id
uint32 step
uint32[] episode_ids
uint32 action_dim          # 1 for discrete tasks
float64[] actions          # row-major (B, action_dim); discrete actions as whole numbers
