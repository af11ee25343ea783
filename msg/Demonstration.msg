# An expert demonstration: observations and actions, and what it cost.
std_msgs/Header header
uint32 round_index
uint32 length              # number of (observation, action) pairs
uint32 observation_dim
float64[] observations     # row-major, length x observation_dim
uint32 action_dim
float64[] actions          # row-major, length x action_dim
uint32 expert_steps        # steps under expert control (counted against the teacher's time)
bool success
float64 goodness           # mean per-step loss of the pre-retraining policy on the demonstration
