# What a run is; in every round's bag so each bag stands alone.
std_msgs/Header header
string run_id
string task
string obs
string method
uint32 seed
uint32 budget
uint32 d0_size
uint32 rollouts_per_round
uint32 heldout_size
string d0_sha              # fingerprints of the D0 and held-out configurations
string heldout_sha
string expert              # which expert and which policy class (the fairness checks)
string policy
string config_yaml         # the validated run config as a ROS parameter file
string[] package_names     # the software the run used, with package_versions
string[] package_versions
uint32 schema_version      # the bags' layout (recording.bags.BAG_SCHEMA); 0 in bags written
                           # before it was recorded, read as 1
