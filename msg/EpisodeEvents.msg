# The start or the end of every episode of one rollout, in one message: a rollout of 200
# episodes announces its starts and its ends with one message each.
uint8 START=0
uint8 END=1
std_msgs/Header header
uint32 rollout_id
uint8 event
string purpose
bool from_anchor
uint32[] episode_ids       # the rollout's episodes, in batch order
uint32 config_length
float64[] configs          # row-major (episodes, config_length): what each was reset to
bool[] success             # END only
uint32[] lengths           # END only: steps each episode took in this rollout
uint32 state_length
float64[] final_states     # END only: row-major (episodes, state_length), the privileged
                           # state after the last step (the 'end' frame)
