# Start and end of an episode in a rollout.
uint8 START=0
uint8 END=1
std_msgs/Header header
uint32 rollout_id
uint32 episode_id
uint8 event
string purpose
float64[] config           # the configuration the episode was reset to
bool from_anchor
bool success               # END only
uint32 length              # END only: steps taken in this rollout
float64[] final_state      # END only: privileged state after the last step (the 'end' frame)
