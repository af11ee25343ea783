"""The three prompt templates of Appendix K, as the paper gives them, and their filling.

The templates are kept verbatim; what varies is filled from the round's data: the task
description and the rendered constraint store (``{kag_text}``), the VLM's report, the
closed vocabularies from the store, the target mode's summary, the cited failures one line
each, and the rejection feedback of earlier attempts.
"""
from __future__ import annotations

PERCEPTION_SYSTEM = (
    "You are analyzing a robot manipulation failure from rendered frames. Be concrete and "
    "spatial; describe what you actually see, not generic advice.")

PERCEPTION_USER = (
    "You are analyzing a robot manipulation failure. The attached frames are, in order: "
    "start, first_uncertain, end (the first_uncertain frame is the policy's first uncertain "
    "step t*, where per-step loss first stays high).\n"
    "Task: {task_description}\n"
    "Describe what went wrong. Focus on: where in the trajectory the failure occurs, the "
    "robot/gripper configuration at t*, and what object or contact state caused it. "
    "~120 words, concrete and spatial.")

FRAME_NAMES = ("start", "first_uncertain", "end")

LABELLING_SYSTEM = (
    "You are a robot-manipulation failure analyst. Classify the root cause and trajectory "
    "phase using ONLY the provided categories and the KAG facts. Output strict JSON, no "
    "prose, no code fences.")

LABELLING_USER = (
    "TASK: {task_description}\n"
    "{kag_text}\n"
    "VLM FAILURE DESCRIPTION (the only visual evidence): {vlm_report}\n"
    "Identify the root cause category and the trajectory phase where the failure occurred.\n"
    "root_cause in [{root_causes}]\n"
    "phase      in [{phases}]\n"
    "Output ONLY this JSON:\n"
    '{{"root_cause": "<one of the categories>",\n'
    ' "phase": "<one of the phases>",\n'
    ' "rationale": "<one sentence grounded in the VLM description and a KAG fact>"}}')

PRESCRIPTION_SYSTEM = (
    "You are a demonstration coach for an interactive imitation-learning loop. The target "
    "failure mode has already been selected by the geometric allocation stage. You decide "
    "only HOW to spend ONE expert demonstration intended to address this selected mode.\n\n"
    "Do not re-cluster the failures, select another failure mode, or generate policy "
    "actions. Ground the request only in the supplied failure evidence and environmental "
    "constraints.\n\n"
    "Reason briefly, then end with EXACTLY two lines:\n"
    "(1) a decision line in the required format; and\n"
    "(2) a confidence line:\n"
    "CONFIDENCE: <integer 0-100> - <one-line rationale> reporting how confident you are "
    "that this demonstration will improve the policy.")

PRESCRIPTION_USER = (
    "TASK: {task_description}\n"
    "{kag_block}"
    "PRESELECTED TARGET FAILURE MODE: {cluster_summary}\n"
    "CITED FAILURES FROM THIS MODE: {failure_analyses}\n"
    "FEEDBACK: {validation_feedback}\n\n"
    "AVAILABLE PRESCRIPTION TYPES:\n\n"
    "{arms}")

SELECT_ARM = (
    "(A) SELECT ep<ID> - one cited failure represents the selected mode. Restore that "
    "failure's anchored state and ask the expert to continue from the first uncertain step "
    "t*. Use SELECT when the mode is geometrically tight or one cited failure provides a "
    "suitable representative correction.")

BRIDGE_ARM = (
    "(B) BRIDGE ep<ID>,ep<ID> - no single cited failure adequately represents the selected "
    "mode. Propose ONE new, feasible starting configuration in an intermediate region "
    "between two or three cited failures. Use BRIDGE when the failures are geometrically "
    "spread but represent the same selected mode.")

DECISION_FORMAT = (
    "Decision line format: 'SELECT ep<ID>'{bridge_format}. Cite only the episodes listed "
    "above.")

BRIDGE_FORMAT = (
    " or 'BRIDGE ep<ID>,ep<ID>[,ep<ID>] CONFIG=[v1,...,v{n}]' with the {n} configuration "
    "values in the order {fields}")


def perception_user(task_description: str) -> str:
    return PERCEPTION_USER.format(task_description=task_description)


def labelling_user(task_description: str, kag_text: str, vlm_report: str,
                   root_causes: list[str], phases: list[str]) -> str:
    return LABELLING_USER.format(task_description=task_description, kag_text=kag_text,
                                 vlm_report=vlm_report, root_causes=", ".join(root_causes),
                                 phases=", ".join(phases))


def prescription_user(task_description: str, kag_text: str, cluster_summary: str,
                      failure_analyses: str, validation_feedback: str, bridging: bool,
                      config_fields: list[str]) -> str:
    arms = SELECT_ARM + ("\n\n" + BRIDGE_ARM if bridging else "")
    bridge = BRIDGE_FORMAT.format(n=len(config_fields), fields=", ".join(config_fields)) \
        if bridging else ""
    arms += "\n\n" + DECISION_FORMAT.format(bridge_format=bridge)
    return PRESCRIPTION_USER.format(
        task_description=task_description, kag_block=f"{kag_text}\n" if kag_text else "",
        cluster_summary=cluster_summary, failure_analyses=failure_analyses,
        validation_feedback=validation_feedback, arms=arms)
