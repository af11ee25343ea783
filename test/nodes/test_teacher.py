"""The teacher's ROS interface (issue 20): a teacher client answers the requests of the
relay's desk and drives the demonstrations on the expert stream; a decline is a rejected
attempt with check ``teacher`` that costs no demonstration; a teacher who walks away ends
the run early, nothing spent."""
import json
import subprocess
import sys

from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.runner.in_process import run_in_process

from .conftest import our_node_processes, ros_env, run_cli


def _teacher(domain: int, *params: str) -> subprocess.Popen:
    args = ["--ros-args", "-p", "task:=gridworld"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen([sys.executable, "-m", "diseil_ros.nodes.scripted_teacher", *args],
                            env=ros_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)


def _taught(tmp_path, domain, budget: int, *params: str, settings=()) -> dict:
    teacher = _teacher(domain, *params)
    try:
        out = tmp_path / "run"
        args = ["run", "--seed", "0", "--budget", str(budget), "--out", str(out),
                "--set", "expert=teacher"]
        for s in settings:
            args += ["--set", s]
        res = run_cli(args, domain, timeout=600)
        assert res.returncode == 0, res.stdout + res.stderr
        return json.loads((out / "summary.json").read_text())
    finally:
        teacher.kill()
        teacher.wait()


def _without_teacher(summary) -> dict:
    out = decisions(summary)
    out["rounds"] = [{k: v for k, v in r.items() if k != "taught_by"} for r in out["rounds"]]
    out.pop("config", None)  # expert: teacher
    return out


def test_a_scripted_teacher_through_the_interface_decides_as_the_built_in_expert(tmp_path, domain):
    taught = _taught(tmp_path, domain, 20)
    scripted = run_in_process(load_config(overrides={"seed": 0, "budget": 20}), progress=False)
    assert _without_teacher(taught) == _without_teacher(scripted)
    assert {r["taught_by"] for r in taught["rounds"]} == {"bfs-oracle"}
    assert all(r["timings"]["teacher_seconds"] > 0 for r in taught["rounds"])
    assert not our_node_processes(domain)


def test_a_declined_proposal_is_a_teacher_rejection_and_costs_no_demonstration(tmp_path, domain):
    taught = _taught(tmp_path, domain, 3, "decline_first:=1")
    first = taught["rounds"][0]
    assert [r["check"] for r in first["rejected"]] == ["teacher"]
    assert "scripted decline" in first["rejected"][0]["reason"]
    # who declined, and the seconds it took, in the summary and the round's timings
    assert first["rejected"][0]["teacher"] == "bfs-oracle" and first["rejected"][0]["seconds"] > 0
    assert first["timings"]["declined_seconds"] == first["rejected"][0]["seconds"]
    assert taught["demonstrations_used"] == 3 and len(taught["expert_steps"]) == 3
    assert all(r["taught_by"] == "bfs-oracle" for r in taught["rounds"])
    assert all(r["timings"]["decision_seconds"] > 0 for r in taught["rounds"])


def test_a_teacher_who_never_answers_times_out_and_the_run_stops_early(tmp_path, domain):
    out = tmp_path / "absent"
    res = run_cli(["run", "--seed", "0", "--budget", "2", "--out", str(out), "--set", "expert=teacher",
                   "--set", "teacher.idle_timeout_s=0.5", "--set", "prescribe.j_max=2"], domain,
                  timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["demonstrations_used"] == 0
    assert summary["ended"]["status"] == "stopped_early"
    assert "the teacher did not demonstrate" in summary["stopped_early"]
    # the terminal says what the run waits for, where to answer it, and why it stopped
    assert (f"waiting for the teacher to answer the proposal at the station (diseil teach with "
            f"ROS_DOMAIN_ID={domain}); it waits up to 0.5 s") in res.stderr, res.stderr[-2000:]
    assert f"stopped early, in {summary['stopped_early']}" in res.stdout, res.stdout[-2000:]


def test_an_edited_start_is_checked_and_demonstrated_from(tmp_path, domain):
    boxed_in = "0,0,4,4,0,1,1,0,3,3"  # obstacles beside the start: no path, refused at the desk
    taught = _taught(tmp_path, domain, 1, f"edits:={boxed_in};proposal")
    first = taught["rounds"][0]
    assert first["rejected"] == []  # a refused edit goes back to the teacher, not an attempt
    # the summary says who edited the start, from which proposal, and what was refused
    assert first["edited_by"] == "bfs-oracle" and first["proposed_config"] == first["start_config"]
    assert len(first["refused_edits"]) == 1 and "start:" in first["refused_edits"][0]
    assert first["anchor_step"] is None  # the proposal's configuration, from a reset
    assert first["prescription_kind"] == "SELECT" and len(first["start_config"]) == 10
    assert first["taught_by"] == "bfs-oracle" and taught["demonstrations_used"] == 1


def test_an_answer_without_the_stations_credential_is_refused_and_the_request_stays_open(
        tmp_path, domain, monkeypatch):
    """Any rclpy node on the domain could decline a live request for the teacher; now only a
    client holding the station's key can answer, and the request waits for the teacher."""
    import time

    from diseil_ros.msg import TeachingRequest
    from diseil_ros.nodes import topics
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.services import call
    from diseil_ros.nodes.teacher_desk import LATCHED
    from diseil_ros.srv import AnswerTeacher

    from .conftest import taught_run
    from .test_services import _client

    run = taught_run("gridworld", tmp_path / "run", domain, [])
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    teacher = None
    try:
        with spinning_node("intruder", domain_id=domain) as node:
            seen: list[TeachingRequest] = []
            node.create_subscription(TeachingRequest, topics.TEACHER_REQUEST, seen.append, LATCHED)
            deadline = time.monotonic() + 300
            while not (seen and seen[-1].phase == TeachingRequest.DECIDING):
                assert run.poll() is None and time.monotonic() < deadline, "no request shown"
                time.sleep(0.05)
            open_id = seen[-1].request_id
            client = _client(node, AnswerTeacher, topics.TEACHER_ANSWER)
            for credential in ("", "0" * 64):
                res = call(client, AnswerTeacher.Request(request_id=open_id, teacher="mallory",
                                                         answer=AnswerTeacher.Request.DECLINE,
                                                         credential=credential), 60)
                assert not res.ok and "credential" in res.message, res.message
            time.sleep(1.0)
            assert seen[-1].phase == TeachingRequest.DECIDING and seen[-1].request_id == open_id
            teacher = _teacher(domain)  # the teacher's own client, with the key: the run goes on
            out, _ = run.communicate(timeout=600)
            assert run.returncode == 0, out[-3000:]
    finally:
        if teacher is not None:
            teacher.kill()
            teacher.wait()
        if run.poll() is None:
            run.kill()
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    first = summary["rounds"][0]
    assert first["rejected"] == [] and first["taught_by"] == "bfs-oracle"  # mallory left no mark
