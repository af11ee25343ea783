"""The teacher station on a robot task (issue 20): a Lift run with ``expert=teacher``; a
person, played by a script that holds keys in headless chromium as the scripted expert
would steer, accepts the request and teleoperates the arm through the page. The bag then
holds one demonstration taught by the person, as long as the steps the station drove, and
the page's picture kept up with the arm at 10 frames a second or more."""
import json
import os
import time
import urllib.request
from pathlib import Path

import numpy as np

from diseil_ros.recording.replay import read_bag
from diseil_ros.station.teleop import MOTION_KEYS, STILL_KEY
from diseil_ros.tasks import make_task

from .conftest import headless_chromium, our_node_processes, person_at_the_page, taught_run
from .test_graph_robot import TINY

DEADBAND = (0.25, 0.25, 0.25, 0.15, 0.15, 0.15)  # of the expert's action, per component


# what the person looks at; not the whole view, whose pictures would cost the CPU that
# renders the next frame
LOOK = ("const v = window.station; return {request: {phase: v.request.phase, steps: v.request.steps},"
        " step: v.step, gripper: v.gripper};")


def keys_for(action: np.ndarray) -> set[str]:
    """The keys a person would hold to move as the expert's action does."""
    held = set()
    for key, (index, sign) in MOTION_KEYS.items():
        if sign * action[index] > DEADBAND[index]:
            held.add(key)
    return held or {STILL_KEY}  # nothing to move: let time pass (the gripper closes)


def test_a_person_teleoperates_lift_through_the_page(station, domain, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    url, _ = station
    out = tmp_path / "lift"
    run = taught_run("lift", out, domain, TINY)
    task = make_task("lift")
    driver = headless_chromium()
    shots: dict[str, bytes] = {}
    held: set[str] = set()
    frame_times: list[float] = []
    try:
        driver.get(url)
        body = driver.find_element(By.TAG_NAME, "body")
        for view in person_at_the_page(driver, run, LOOK, 500, shots):
            request, step = view["request"], view.get("step")
            if request["phase"] == "demonstrating" and step:
                action = task.expert_actions_at(np.array([step["privileged"]]))[0]
                want = keys_for(action)
                if (action[6] > 0) != (view["gripper"] == "closed"):
                    body.send_keys(" ")  # toggles the gripper
                    time.sleep(0.1)
                chain = ActionChains(driver)
                for key in held - want:
                    chain.key_up(key)
                for key in want - held:
                    chain.key_down(key)
                if want != held:
                    chain.perform()
                held = want
                if request["steps"] > 40 and "demonstrating" not in shots:
                    shots["demonstrating"] = driver.get_screenshot_as_png()
            elif request["phase"] != "demonstrating" and held:
                ActionChains(driver).release().perform()
                held = set()
        frame_times = driver.execute_script("return window.stationFrames")
        state_url = url.replace("/?token=", "/state?token=")
        driven = json.loads(urllib.request.urlopen(state_url, timeout=10).read())["driven"]
        shots["history"] = driver.get_screenshot_as_png()
    finally:
        driver.quit()
    output = run.stdout.read()
    assert run.returncode == 0, output[-3000:]
    shot_dir = Path(os.environ.get("DISEIL_STATION_SHOTS", tmp_path))  # results/teacher/
    for name, png in shots.items():
        (shot_dir / f"lift_{name}.png").write_bytes(png)
    summary = json.loads((out / "summary.json").read_text())
    (round_,) = summary["rounds"]
    assert round_["taught_by"] == "person" and round_["timings"]["teacher_seconds"] > 0
    (demo,) = read_bag(out / "round_001")["/diseil/demonstration"]
    assert demo.taught_by == "person" and demo.action_dim == 7
    assert [demo.expert_steps] == list(driven.values())  # every step the station drove, once
    actions = np.asarray(demo.actions).reshape(demo.length, 7)
    assert np.abs(actions[:, :6]).max() > 0 and set(np.unique(actions[:, 6])) <= {-1.0, 1.0}
    intervals = np.diff(frame_times)
    if "DISEIL_STATION_SHOTS" in os.environ:
        (shot_dir / "lift_frames.json").write_text(json.dumps({
            "frames": len(frame_times), "median_interval_ms": float(np.median(intervals)),
            "frames_per_second": float(1000.0 / np.median(intervals)),
            "p90_interval_ms": float(np.percentile(intervals, 90)),
            "demonstration_steps": demo.expert_steps, "success": bool(demo.success),
            "teacher_seconds": demo.teacher_seconds}, indent=2) + "\n")
    assert len(intervals) >= 20 and np.median(intervals) <= 100.0, intervals  # >= 10 Hz
    assert not our_node_processes(domain)
