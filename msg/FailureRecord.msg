# One failed episode as the failure monitor sees it (Section 3, Perceive).
std_msgs/Header header
uint32 episode_id
uint32 round_index
uint32 t_star              # flagged step (eq:flag): first sustained crossing, or argmax fallback
bool crossed               # false when t_star fell back to argmax of the loss trace
uint32 episode_length      # T_i
float64 eta                # threshold in force when the episode was flagged
float64[] anchor_state     # privileged simulator state at t_star (restore-anchor input)
float64[] final_state      # privileged state when the episode ended (the 'end' frame)
float64[] start_config     # the configuration the episode was reset to
float64[] descriptor       # phi_i, the task's 6-D geometric descriptor
float64 peak_loss          # max_t loss
float64[] loss_trace       # per-step loss l_t for t in [0, T_i)
uint32 state_dim           # the trajectory, for offline analysis (diseil render, diseil report):
float64[] states          # row-major (T_i, state_dim): privileged state before each step
uint32 action_dim
float64[] actions         # row-major (T_i, action_dim): the policy's action at each step
string root_cause          # from the task store's vocabulary; empty when unlabelled
string phase
string true_cause          # ground truth from the privileged trajectory (Task.failure_cause);
string true_phase          # empty where the task has no oracle for it
