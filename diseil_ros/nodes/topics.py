"""Names, QoS and numbering shared by the nodes: topics, services, rollout purposes and
controllers (the constants of ``Rollout.srv``), the stream QoS, and the rollout-id scheme."""
import itertools
import os
from collections.abc import Iterator

from diseil_ros.srv import Rollout as _Rollout  # the generated module loads no rclpy

# Stream QoS (reliable, depth 1000: a burst of episode events is never overwritten before a
# slow subscriber reads it) is ``nodes.qos.STREAM_QOS``: rclpy.qos loads rclpy's extension,
# which a coordinator must not hold before it forks its nodes (graph.children).

SCREENING = _Rollout.Request.SCREENING
HELDOUT = _Rollout.Request.HELDOUT
SOLVABILITY = _Rollout.Request.SOLVABILITY
WATCHED_PURPOSE = _Rollout.Request.WATCHED
DEMONSTRATION = _Rollout.Request.DEMONSTRATION
LABELS = _Rollout.Request.LABELS
POLICY = _Rollout.Request.POLICY
EXPERT = _Rollout.Request.EXPERT
TEACHER = _Rollout.Request.TEACHER  # a person, or any teacher client, answers the expert stream
PURPOSES = frozenset({SCREENING, HELDOUT, SOLVABILITY, WATCHED_PURPOSE, DEMONSTRATION, LABELS})
CONTROLLERS = frozenset({POLICY, EXPERT, TEACHER})
POLICY_PURPOSES = frozenset({SCREENING, HELDOUT, SOLVABILITY, WATCHED_PURPOSE})  # the rest: expert
# Rollouts of which only the outcome is read: their steps get actions and no per-step loss.
OUTCOME_ONLY = frozenset({HELDOUT, SOLVABILITY})
# Every name is relative: it resolves under the node's namespace, so that
# `--ros-args -r __ns:=/station_a` gives a station its own topics and services
# (/station_a/diseil/...) and two stations share a ROS domain. Without a namespace the
# names are /diseil/..., and the bags record every topic under that name wherever it ran.
OBSERVATIONS = "diseil/observations"  # steps the policy controls, outcome only
# Steps the policy controls on a screening rollout: the failure monitor reads these alone,
# so the held-out and solvability batches never cost it a read.
SCREENING_OBSERVATIONS = "diseil/screening/observations"
EXPERT_OBSERVATIONS = "diseil/expert/observations"  # steps the expert controls
ACTIONS = "diseil/actions"
STEP_LOSS = "diseil/step_loss"
EPISODE_EVENTS = "diseil/episode_events"

# The rollout purpose whose streams the failure monitor reads (a round's screening pools).
MONITORED_PURPOSE = SCREENING

ROLLOUT = "diseil/rollout"
RESET_TO_CONFIG = "diseil/reset_to_config"
RESTORE_ANCHOR = "diseil/restore_anchor"
FIT = "diseil/fit"
TRAJECTORY_LOSS = "diseil/trajectory_loss"
GET_FAILURES = "diseil/get_failures"
PARTITION = "diseil/partition"
PRESCRIBE = "diseil/prescribe"
CHECK_CONSTRAINT = "diseil/check_constraint"
DEMONSTRATE = "diseil/demonstrate"
PREPARE_WATCH = "diseil/prepare_watch"
WATCH_RESULT = "diseil/watch_result"
TEACHER_REQUEST = "diseil/teacher/request"  # TeachingRequest, latched
TEACHER_ANSWER = "diseil/teacher/answer"  # AnswerTeacher: a teacher client answers it
TEACHER_CONSULT = "diseil/teacher/consult"  # ConsultTeacher: the prescriber asks the relay

SERVICES = {
    "sim_bridge": [ROLLOUT, RESET_TO_CONFIG, RESTORE_ANCHOR],
    "policy": [FIT, TRAJECTORY_LOSS, PREPARE_WATCH, WATCH_RESULT],
    "failure_monitor": [GET_FAILURES],
    "clusterer": [PARTITION],
    "prescriber": [PRESCRIBE, CHECK_CONSTRAINT],
    "expert_relay": [DEMONSTRATE],  # and, with a teacher, TEACHER_CONSULT and TEACHER_ANSWER
}

# Rollout ids: the coordinator numbers its own; nodes that start rollouts use their own ranges.
# The simulator bridge refuses an id it has run before, so a node the coordinator restarted
# (``INCARNATION_ENV``: 1 for the first restart) numbers from further up its range.
PRESCRIBER_ROLLOUTS = 0x8000_0000
EXPERT_ROLLOUTS = 0x4000_0000
INCARNATION_ENV = "DISEIL_NODE_INCARNATION"
INCARNATION_STRIDE = 0x0800_0000  # 8 incarnations in a node's 2^30 ids; 3 restarts are allowed
SCREENING_POOL_ROLLOUTS = 0x2000_0000
WATCHED_POOL_ROLLOUTS = 0x1000_0000


def node_rollout_ids(first: int) -> Iterator[int]:
    """The rollout ids a node numbers from ``first``, past those of its earlier incarnations."""
    incarnation = int(os.environ.get(INCARNATION_ENV, "0"))
    if not 0 <= incarnation < 8:
        raise ValueError(f"{INCARNATION_ENV} must be in [0, 8), got {incarnation}")
    return itertools.count(first + incarnation * INCARNATION_STRIDE)


def screening_rollout_id(round_index: int, pool: int) -> int:
    """A round's first screening pool is rollout 4r + 1 (4r + 2 is its held-out evaluation);
    further pools, screened when the first holds no failure, number from their own range."""
    return 4 * round_index + 1 if pool == 0 else SCREENING_POOL_ROLLOUTS + 8 * round_index + pool


def watched_rollout_id(round_index: int, pool: int) -> int:
    """A round's watched pools (a gate's, STAGGER's) number from their own range."""
    return WATCHED_POOL_ROLLOUTS + 8 * round_index + pool


def heldout_rollout_id(round_index: int) -> int:
    return 4 * round_index + 2


RETRY_STRIDE = 0x0400_0000
MAX_ATTEMPTS = 4


def attempt_rollout_id(rollout_id: int, attempt: int) -> int:
    """The id of a rollout in the ``attempt``-th run of its round (0: the first), so that a
    node that outlived a lost attempt never mixes its streams with the new attempt's."""
    if not 0 <= attempt < MAX_ATTEMPTS:
        raise ValueError(f"a round runs at most {MAX_ATTEMPTS} times, not {attempt + 1}")
    return rollout_id + attempt * RETRY_STRIDE
