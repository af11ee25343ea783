# Where an episode begins: a configuration reset, or an anchored state at step anchor_step
# of an earlier episode from that configuration (a SELECT, a gate's query).
# The field order keeps an empty anchor_state readable by rosbags' CDR reader (an empty
# float64[] right after a non-empty float64[] is padded differently by it and Fast-CDR).
float64[] config           # the configuration xi
uint32 anchor_step
float64[] anchor_state     # the task's privileged state to restore (from_anchor only)
bool from_anchor
