# A prescription attempt the checks turned down (eq:verify); it costs no budget.
uint32 attempt             # j, 1-based
string kind                # SELECT, BRIDGE, or empty when the reply did not parse
uint32[] cited_episode_ids
string teacher             # check teacher: who declined
float64 seconds            # check teacher: seconds from the proposal shown to the decline
float64[] config           # the decoded configuration xi^(j), when there was one
string check               # parse, citation, shape, workspace, reachability, valid_path, solved
string reason              # the reason fed back to the next attempt
