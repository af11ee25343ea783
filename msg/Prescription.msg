# The accepted request sent to the expert (every method makes one per round).
string SELECT="SELECT"     # the expert continues from a cited failure's anchor at t*
string BRIDGE="BRIDGE"     # a new start configuration built from >= 2 cited failures
string FALLBACK="FALLBACK" # the nearest untried failure after J_max rejections
string QUERY="QUERY"       # a query gate fired: the expert takes over at that state
string STATES="STATES"     # STAGGER: the expert labels single states
std_msgs/Header header
uint32 round_index
string prescriber          # name of the prescriber (or method) that produced it
string kind                # one of the constants above
uint32[] cited_episode_ids
Start start
RejectedAttempt[] rejected
int32 confidence           # 0-100 when the prescriber reports one, -1 otherwise
string rationale           # the prescriber's: why this start for the target mode
string target_label       # the target mode's majority root-cause label; empty when unlabelled
string target_reason       # why the target mode (ModeSet.target_reason)
string edited_by           # the teacher who edited the proposal's start; empty when not edited
string[] refused_edits     # "check: reason" of each edit of the teacher's a check refused
float64[] proposed_config  # the proposal's configuration as the prescriber made it: the
                           # start's, unless a teacher edited it (never empty: an empty
                           # float64[] is framed differently by Fast CDR and rosbags)
