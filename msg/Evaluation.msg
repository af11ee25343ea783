# Held-out success of the policy after a round's refit.
std_msgs/Header header
uint32 round_index
uint32 demonstrations     # demonstrations added beyond D0 when evaluated
uint32 n_episodes
bool[] successes
float64 success_rate
