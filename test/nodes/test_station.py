"""The teacher station in a real headless browser (issue 20): a person, played by key
presses sent to Debian's chromium through selenium, declines the first request with a
reason, accepts the next ones and drives every demonstration with the arrow keys; the page
reloads in the middle of one. The bags then hold one ``teacher`` rejection and three
demonstrations taught by the person, each as long as the keys pressed for it."""
import base64
import contextlib
import io
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from diseil_ros.tasks import make_task

from .conftest import headless_chromium, our_node_processes, ros_env

REASON = "I would rather show a start nearer the goal"


def test_the_station_refuses_requests_without_its_token_and_sockets_from_elsewhere(station):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    url, port = station
    token = url.split("token=")[1]
    for bad in (f"http://127.0.0.1:{port}/", f"http://127.0.0.1:{port}/?token=wrong",
                f"http://127.0.0.1:{port}/state"):
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(bad, timeout=5)
        assert refused.value.code == 403
    assert json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/state?token={token}",
                                             timeout=5).read())["request"]["phase"] == "idle"
    for origin, query in (("http://evil.example", token), (f"http://127.0.0.1:{port}", "wrong")):
        with pytest.raises(InvalidStatus):
            connect(f"ws://127.0.0.1:{port}/ws?token={query}", origin=origin, open_timeout=5)
    with connect(f"ws://127.0.0.1:{port}/ws?token={token}", origin=f"http://127.0.0.1:{port}",
                 open_timeout=5) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "state"


def test_a_person_declines_then_teaches_three_demonstrations_in_the_browser(
        station, domain, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    url, _ = station
    out = tmp_path / "taught"
    run = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--seed", "0",
                            "--budget", "3", "--out", str(out), "--set", "expert=teacher"],
                           env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    driver = headless_chromium()
    task, arrows = make_task("gridworld"), [Keys.ARROW_UP, Keys.ARROW_DOWN, Keys.ARROW_LEFT,
                                            Keys.ARROW_RIGHT]
    answered, pressed, keys = set(), set(), {}  # request ids; (rollout, step); rollout -> keys
    reloaded, shots, stale_seen = False, [], 0
    try:
        driver.get(url)
        deadline = time.monotonic() + 400
        while run.poll() is None:
            assert time.monotonic() < deadline, "the taught run did not finish"
            view = driver.execute_script("return window.station")
            request, step = view["request"], view.get("step")
            if request["phase"] == "deciding" and request["request_id"] not in answered:
                answered.add(request["request_id"])
                shots.append(driver.get_screenshot_as_png())
                ask = driver.find_element(By.ID, "ask").text  # the teacher reads why
                assert "Why this start: " in ask and "Why this mode: mode " in ask, ask
                captions = [c.text for c in driver.find_elements(By.CSS_SELECTOR, "#frames figcaption")]
                assert captions[-1] == "the proposed start", captions  # drawn, whatever its kind
                live = driver.find_element(By.ID, "live")  # a past demonstration's end is not live
                if live.is_displayed():
                    assert "stale" in live.get_attribute("class")
                    assert driver.find_element(By.ID, "livenote").text.startswith("Not live")
                    stale_seen += 1
                if len(answered) == 1:
                    driver.find_element(By.ID, "reason").send_keys(REASON)
                    driver.find_element(By.ID, "decline").click()
                    confirm = time.monotonic() + 30  # the decline is confirmed, its box emptied
                    while not driver.find_element(By.ID, "message").text.startswith("Declined"):
                        assert time.monotonic() < confirm, driver.find_element(By.ID, "message").text
                        time.sleep(0.05)
                    assert driver.find_element(By.ID, "reason").get_attribute("value") == ""
                else:
                    driver.find_element(By.ID, "accept").click()
            elif request["phase"] == "demonstrating" and step \
                    and (step["rollout_id"], step["step"]) not in pressed:
                pressed.add((step["rollout_id"], step["step"]))
                assert "stale" not in driver.find_element(By.ID, "live").get_attribute("class")
                action = int(task.expert_actions_at(np.array([step["privileged"]]))[0])
                driver.find_element(By.TAG_NAME, "body").send_keys(arrows[action])
                keys[step["rollout_id"]] = keys.get(step["rollout_id"], 0) + 1
                if len(keys) == 2 and keys[step["rollout_id"]] == 1 and not reloaded:
                    driver.refresh()  # mid-demonstration: the graph holds the state
                    reloaded = True
            time.sleep(0.03)
        # the run's graph is gone: the page says it finished, not that a round is training
        deadline = time.monotonic() + 60
        while driver.find_element(By.ID, "phase").text != "ended":
            assert time.monotonic() < deadline, driver.find_element(By.ID, "ask").text
            time.sleep(0.2)
        assert driver.find_element(By.ID, "ask").text == \
            "The run has finished: 3 of 3 demonstrations used, the whole budget."
        assert driver.find_element(By.ID, "status").text.startswith("run ended · ")
        assert not driver.find_element(By.ID, "accept").is_enabled()
        # the last picture is the state after the last step: the agent on the goal, which
        # hides the goal's green (it froze one cell before the goal)
        frame = driver.execute_script("return window.station.frame")
        picture = np.asarray(Image.open(io.BytesIO(base64.b64decode(frame.split(",", 1)[1]))))
        assert not np.all(picture[..., :3] == (0, 200, 0), axis=-1).any()
        assert not driver.find_elements(By.CSS_SELECTOR, "#frames figure")  # nothing stale
        shots.append(driver.get_screenshot_as_png())
    finally:
        driver.quit()
    output = run.stdout.read()
    assert run.returncode == 0, output
    assert reloaded and stale_seen >= 1
    shot_dir = Path(os.environ.get("DISEIL_STATION_SHOTS", tmp_path))  # results/teacher/
    for name, png in zip(("request", "after_decline", "second_request", "history"),
                         shots[:3] + shots[-1:]):
        (shot_dir / f"gridworld_{name}.png").write_bytes(png)
    summary = json.loads((out / "summary.json").read_text())
    rejected = [r for round_ in summary["rounds"] for r in round_["rejected"]]
    assert [(r["check"], r["reason"]) for r in rejected] == [("teacher", REASON)]
    assert [r["taught_by"] for r in summary["rounds"]] == ["person"] * 3
    assert all(r["timings"]["teacher_seconds"] > 0 for r in summary["rounds"])
    assert summary["expert_steps"] == list(keys.values())  # no step lost or repeated
    assert not our_node_processes(domain)


def test_a_killed_run_is_shown_as_stopped_not_as_waiting_for_keys(station, domain, tmp_path):
    """A run killed mid-demonstration left the page saying "you drive"; the station now sees
    the run's desk gone, and the round report says the budget was not spent."""
    import signal

    from selenium.webdriver.common.by import By

    url, _ = station
    run = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--seed", "0",
                            "--budget", "3", "--out", str(tmp_path / "killed"), "--set",
                            "expert=teacher"], env=ros_env(domain), stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    driver = headless_chromium()
    try:
        driver.get(url)
        deadline = time.monotonic() + 240
        while driver.execute_script("return window.station.request.phase") != "deciding":
            assert run.poll() is None and time.monotonic() < deadline, "no request came"
            time.sleep(0.1)
        driver.find_element(By.ID, "accept").click()
        while driver.execute_script("return window.station.request.phase") != "demonstrating":
            assert time.monotonic() < deadline, "the demonstration did not start"
            time.sleep(0.1)
        assert driver.find_element(By.ID, "stepinfo").text.startswith("you drive")
        run.send_signal(signal.SIGKILL)
        run.wait(30)
        deadline = time.monotonic() + 60
        while driver.find_element(By.ID, "phase").text != "ended":
            assert time.monotonic() < deadline, driver.find_element(By.ID, "ask").text
            time.sleep(0.2)
        ask = driver.find_element(By.ID, "ask").text
        assert ask.startswith("The run stopped before its end (0 of 3 demonstrations used)"), ask
        assert driver.find_element(By.ID, "stepinfo").text == ""
    finally:
        driver.quit()
        if run.poll() is None:
            run.kill()
    deadline = time.monotonic() + 30
    while our_node_processes(domain):  # the graph's nodes follow their coordinator out
        assert time.monotonic() < deadline, our_node_processes(domain)
        time.sleep(0.2)


def test_an_open_tab_reconnects_to_a_restarted_station(domain):
    """A restarted station had a new token, and the old tab said "reconnecting..." for ever;
    the token now comes from the station's key, so the tab picks up the new station."""
    from selenium.webdriver.common.by import By

    from .conftest import _free_port

    port = _free_port()

    def teach():
        proc = subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "teach", "--port",
                                 str(port)], env=ros_env(domain),
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        line = proc.stdout.readline()
        assert "station: http://127.0.0.1:" in line, line
        return proc, line.split("station: ", 1)[1].strip()

    def status_becomes(driver, wanted):
        deadline = time.monotonic() + 60
        while not driver.find_element(By.ID, "status").text.startswith(wanted):
            assert time.monotonic() < deadline, driver.find_element(By.ID, "status").text
            time.sleep(0.2)

    first, url = teach()
    driver = headless_chromium()
    try:
        driver.get(url)
        status_becomes(driver, "connected")
        first.terminate()
        first.wait(20)
        status_becomes(driver, "reconnecting")
        second, again = teach()
        try:
            assert again == url  # the same token
            status_becomes(driver, "connected")
        finally:
            second.terminate()
            second.wait(20)
    finally:
        driver.quit()
        if first.poll() is None:
            first.kill()


def test_a_second_window_only_views_until_it_takes_control(station):
    """Two windows were two controllers: one key in each moved the agent two cells. The
    second window now views (its answers and keys are refused) until it takes control."""
    from selenium.webdriver.common.by import By
    from websockets.sync.client import connect

    url, port = station
    first, second = headless_chromium(), headless_chromium()

    def role_is(driver, text):
        deadline = time.monotonic() + 30
        while driver.find_element(By.ID, "role").text != text:
            assert time.monotonic() < deadline, driver.find_element(By.ID, "role").text
            time.sleep(0.1)
    try:
        first.get(url)
        role_is(first, "· this window controls")
        second.get(url)
        role_is(second, "· this window only views")
        assert second.find_element(By.ID, "takecontrol").is_displayed()
        assert not first.find_element(By.ID, "takecontrol").is_displayed()
        # a third client, a socket of its own, views too: what it sends to act is refused
        token = url.split("token=")[1]
        with connect(f"ws://127.0.0.1:{port}/ws?token={token}", origin=f"http://127.0.0.1:{port}",
                     open_timeout=5) as ws:
            messages = [json.loads(ws.recv(timeout=5)) for _ in range(2)]
            assert {"type": "role", "role": "viewer"} in messages
            ws.send(json.dumps({"type": "key", "key": "ArrowUp"}))
            refused = json.loads(ws.recv(timeout=5))
            assert refused["type"] == "error" and "only views" in refused["message"]
        second.find_element(By.ID, "takecontrol").click()
        role_is(second, "· this window controls")
        role_is(first, "· this window only views")
        second.quit()  # the controlling window goes: the one left takes over
        role_is(first, "· this window controls")
    finally:
        for driver in (first, second):
            with contextlib.suppress(Exception):
                driver.quit()
