# What a query-gated method (or STAGGER) found on its watched rollouts this round.
std_msgs/Header header
uint32 round_index
float64 signal             # the gate's signal at the queried step (STAGGER: the highest entropy)
uint32 pools               # pools rolled out before the gate fired
uint32 candidates          # episodes whose gate fired in that pool (STAGGER: states labelled)
uint32 n_failed            # failed episodes of that pool
uint32 step                # the queried step (STAGGER: the first labelled state's)
bool episode_failed        # the learner, left to finish the queried episode, failed it
