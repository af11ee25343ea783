# What the teacher station shows a person, published latched on /diseil/teacher/request
# (transient local, depth 1) whenever it changes, so a station that connects late, or a
# page that reloads, sees the request as it stands. The state lives here, not in a page.
uint8 IDLE=0               # nothing is asked
uint8 DECIDING=1           # a proposal waits for the teacher: accept, decline, or edit its start
uint8 DEMONSTRATING=2      # the teacher drives the simulator (expert observations -> actions)
std_msgs/Header header
uint32 request_id          # a new one per proposal shown; an answer names the one it answers
uint8 phase
string task
uint32 round_index
uint32 attempt             # of the round's prescription loop, 1..j_max (0: a demonstration
uint32 j_max               #   asked without a proposal loop: a gate's query, the fallback)
Prescription prescription  # kind, cited episodes, start, rationale, confidence, rejections so far
uint32 target_mode_size
float64 target_severity
uint32[] context_episode_ids
sensor_msgs/Image[] frames # each cited failure at its start, at t* and at its end
string[] frame_captions
string edit_refused        # why the teacher's last edited start was refused; empty otherwise
uint32 rollout_id          # the rollout the teacher drives (DEMONSTRATING)
uint32 steps               # steps the teacher has taken in it
