"""Topic and service names shared by the nodes."""
OBSERVATIONS = "/diseil/observations"  # steps the policy controls, outcome only
# Steps the policy controls on a screening rollout: the failure monitor reads these alone,
# so the held-out and solvability batches never cost it a read.
SCREENING_OBSERVATIONS = "/diseil/screening/observations"
EXPERT_OBSERVATIONS = "/diseil/expert/observations"  # steps the expert controls
ACTIONS = "/diseil/actions"
STEP_LOSS = "/diseil/step_loss"
EPISODE_EVENTS = "/diseil/episode_events"

# The rollout purpose whose streams the failure monitor reads (a round's screening pools).
WATCHED = "screening"

ROLLOUT = "/diseil/rollout"
RESET_TO_CONFIG = "/diseil/reset_to_config"
RESTORE_ANCHOR = "/diseil/restore_anchor"
FIT = "/diseil/fit"
TRAJECTORY_LOSS = "/diseil/trajectory_loss"
GET_FAILURES = "/diseil/get_failures"
PARTITION = "/diseil/partition"
PRESCRIBE = "/diseil/prescribe"
CHECK_CONSTRAINT = "/diseil/check_constraint"
DEMONSTRATE = "/diseil/demonstrate"

SERVICES = {
    "sim_bridge": [ROLLOUT, RESET_TO_CONFIG, RESTORE_ANCHOR],
    "policy": [FIT, TRAJECTORY_LOSS],
    "failure_monitor": [GET_FAILURES],
    "clusterer": [PARTITION],
    "prescriber": [PRESCRIBE, CHECK_CONSTRAINT],
    "expert_relay": [DEMONSTRATE],
}

# Rollout ids: the coordinator numbers its own; nodes that start rollouts use their own ranges.
PRESCRIBER_ROLLOUTS = 0x8000_0000
EXPERT_ROLLOUTS = 0x4000_0000
SCREENING_POOL_ROLLOUTS = 0x2000_0000


def screening_rollout_id(round_index: int, pool: int) -> int:
    """A round's first screening pool is rollout 4r + 1 (4r + 2 is its held-out evaluation);
    further pools, screened when the first holds no failure, number from their own range."""
    return 4 * round_index + 1 if pool == 0 else SCREENING_POOL_ROLLOUTS + 8 * round_index + pool
