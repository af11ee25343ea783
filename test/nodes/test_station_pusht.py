"""The teacher station on Push-T (issue 22): a person, played by a script in headless
chromium, accepts the request and drives the pusher with the mouse, holding the button down
on the picture where the push planner would put the pusher's target, until the episode
ends. The bag then holds one demonstration taught by the person whose actions are the
pointer's positions, one per step the station drove."""
import json
import os
import urllib.request
from pathlib import Path

import numpy as np

from diseil_ros.recording.replay import read_bag
from diseil_ros.tasks import make_task

from .conftest import headless_chromium, our_node_processes, person_at_the_page, taught_run
from .test_graph_robot import TINY

LOOK = ("const v = window.station; return {request: {phase: v.request.phase, "
        "steps: v.request.steps}, step: v.step};")


def test_a_person_pushes_the_t_with_the_mouse(station, domain, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    url, _ = station
    out = tmp_path / "pusht"
    run = taught_run("pusht", out, domain, TINY)
    task = make_task("pusht")
    driver = headless_chromium()
    shots: dict[str, bytes] = {}
    pressed = False
    try:
        driver.get(url)
        for view in person_at_the_page(driver, run, LOOK, 400, shots):
            request, step = view["request"], view.get("step")
            if request["phase"] == "demonstrating" and step:
                live = driver.find_element(By.ID, "live")
                if not live.is_displayed():
                    continue
                action = task.expert_actions_at(np.array([step["privileged"]]))[0]
                width, height = live.size["width"], live.size["height"]
                # offsets from the picture's centre: the action spans the picture, y down
                dx, dy = int(action[0] * width / 2 * 0.98), int(action[1] * height / 2 * 0.98)
                chain = ActionChains(driver).move_to_element_with_offset(live, dx, dy)
                if not pressed:
                    chain.click_and_hold()
                chain.perform()
                pressed = True
                if request["steps"] > 20 and "demonstrating" not in shots:
                    shots["demonstrating"] = driver.get_screenshot_as_png()
            elif pressed:
                ActionChains(driver).release().perform()  # let go: the simulator waits
                pressed = False
        state_url = url.replace("/?token=", "/state?token=")
        driven = json.loads(urllib.request.urlopen(state_url, timeout=10).read())["driven"]
    finally:
        driver.quit()
    output = run.stdout.read()
    assert run.returncode == 0, output[-3000:]
    shot_dir = Path(os.environ.get("DISEIL_STATION_SHOTS", tmp_path))  # results/teacher/
    for name, png in shots.items():
        (shot_dir / f"pusht_{name}.png").write_bytes(png)
    summary = json.loads((out / "summary.json").read_text())
    (round_,) = summary["rounds"]
    assert round_["taught_by"] == "person"
    (demo,) = read_bag(out / "round_001")["/diseil/demonstration"]
    assert demo.taught_by == "person" and demo.action_dim == 2
    assert [demo.expert_steps] == list(driven.values())  # every step the station drove, once
    assert demo.expert_steps >= 20
    actions = np.asarray(demo.actions).reshape(demo.length, 2)
    assert np.abs(actions).max() <= 1.0 and len(np.unique(actions.round(2), axis=0)) > 5
    assert not our_node_processes(domain)
