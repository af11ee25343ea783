# A prescription attempt the checks turned down (eq:verify); it costs no budget.
uint32 attempt             # j, 1-based
string kind                # SELECT or BRIDGE
uint32[] cited_episode_ids
float64[] config           # the decoded configuration xi^(j)
string check               # which check failed: workspace, reachability, valid_path, solved, parse
string reason              # the reason fed back to the next attempt
