# One round of Algorithm 1, as the coordinator closes it.
std_msgs/Header header
uint32 round_index
uint32 demonstrations_used
uint32 budget
uint32 n_failures
uint32 k
uint32 target_mode_size
string prescription_kind
uint32 n_rejected
float64 goodness
uint32 expert_steps
float64 success_rate       # held-out success after this round's refit
float64 eta
float64 shared_seconds     # fit + held-out evaluation
float64 method_seconds     # flagging, descriptors, partition, prioritise, prescribe
