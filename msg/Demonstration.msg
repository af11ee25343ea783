# An expert demonstration: observations and actions, and what it cost.
std_msgs/Header header
uint32 round_index
uint32 length              # number of (observation, action) pairs
uint32 state_dim
float32[] state            # row-major (length, state_dim); empty for image observations
sensor_msgs/Image[] images # one rgb8 frame per step for image observations
uint32 action_dim
float64[] actions          # row-major (length, action_dim)
uint32 privileged_dim
float64[] privileged       # row-major (length, privileged_dim): the task's state at each step
float32[] step_loss        # the round policy's per-step loss on it before the refit (goodness is
                           # its mean); empty for D0 and for a demonstration not yet scored
                           # (float32: an empty float64[] can misalign rosbags' CDR reader)
uint32 expert_steps        # steps under expert control (counted against the teacher's time)
bool success
Start start                # where the expert started
string taught_by           # "scripted" (the oracle) or the teacher who answered ("person", a name)
float64 teacher_seconds    # a teacher's: from the request being shown to the demonstration's end
float64 decision_seconds   # a teacher's: from the request being shown to the answer
