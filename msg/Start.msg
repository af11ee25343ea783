# Where an episode begins: a configuration reset, or an anchored state at step anchor_step
# of an earlier episode from that configuration (a SELECT, a gate's query).
float64[] config           # the configuration xi
bool from_anchor
uint32 anchor_step
float64[] anchor_state     # the task's privileged state to restore (from_anchor only)
