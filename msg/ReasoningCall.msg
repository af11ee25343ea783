# One call to the vision-language model or the prescription model (Appendix K), as sent
# and as answered. Frames are named, not embedded: they are re-rendered from the failure's
# recorded states (start configuration, anchor at t*, final state).
std_msgs/Header header
uint32 round_index
string call                # perception, labelling or prescription
uint32 attempt             # prescription attempt j (1-based); 0 for perception and labelling
uint32[] episode_ids       # the cited failures the call is about
string model
string[] frames            # which frames were attached, e.g. "ep12:start"; empty for text calls
string system_prompt
string user_prompt
string structured_output   # what constrained the reply: json_schema, regex, grammar or none
string constraint          # that schema, regex or grammar, as sent
string reply
string finish_reason
uint32 prompt_tokens
uint32 completion_tokens
float64 latency_s
bool ok                    # the reply arrived, finished and parsed
string error               # why not, when not ok
string parsed              # the parsed result in one line
