# What the round loop carries from a finished round into the next beyond D and the round
# records (both in the bags already): with it `diseil run --resume` continues a run exactly
# where it stopped. Written in every round's bag. (The field order keeps the float64[]
# followed by a float64: rosbags' CDR reader rejects an empty float64[] at the very end.)
std_msgs/Header header
uint32 rounds_done
uint32 demonstrations_used
RngState resets_rng          # the run seed's stream of fresh resets
RngState method_rng          # the method's own stream
MemoryEntry[] memory         # the cluster memory M
uint32 method_state_width    # a method's own carried state as rows (A8: corrected descriptors)
float64[] method_state
float64 eta                  # the threshold the next round flags with
