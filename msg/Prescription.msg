# The accepted request sent to the expert.
std_msgs/Header header
uint32 round_index
string prescriber          # name of the prescriber that produced it
string kind                # SELECT, BRIDGE or FALLBACK
uint32[] cited_episode_ids
float64[] config           # start configuration xi
bool from_anchor           # true: the expert continues from the cited failure's anchor at t_star
uint32 anchor_step
float64[] anchor_state
RejectedAttempt[] rejected
int32 confidence           # 0-100 when the prescriber reports one, -1 otherwise
string rationale
string target_label       # the target mode's majority root-cause label; empty when unlabelled
