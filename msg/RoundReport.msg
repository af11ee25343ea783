# One round of Algorithm 1, as the coordinator closes it.
std_msgs/Header header
uint32 round_index
uint32 demonstrations_used
uint32 budget
string budget_unit         # what budget counts: demonstrations, expert_steps or teacher_seconds
float64 eta                # threshold used to flag this round's failures
float64 goodness           # mean per-step loss of the round's policy on the new demonstration
float64 eta_after          # threshold after the refit
float64 success_rate       # held-out success after this round's refit
bool stopped               # true: the loop ended in this round without a demonstration
string stop_reason
float64 rollout_seconds    # screening rollouts
float64 method_seconds     # flagging, descriptors, partition, prioritise, prescribe
float64 expert_seconds
float64 fit_seconds
float64 shared_seconds     # fit + held-out evaluation
float64 run_elapsed_seconds  # wall time since the run started, when the round closed
